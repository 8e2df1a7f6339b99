// Calibration (cac_calibrate): Monte Carlo outcomes of the deterministic policy from drawn
// states, the certification threshold they justify, and how well the certificate ranks them.
#ifndef CAC_CORE_CALIBRATE_H
#define CAC_CORE_CALIBRATE_H

#include <cstdint>
#include <vector>

#include "core/rl/agent.h"
#include "sim/episode.h"

namespace cac {

// States drawn on env and whether pi_det left the safe set within `horizon` steps of each.
struct Outcomes {
    std::vector<float> obs;       // n x obs_dim
    std::vector<uint8_t> unsafe;  // n
};

// Half the states are resets of env, half states that pi_det visits within `horizon` steps
// of a reset (uniform step; the last state before an earlier termination).
Outcomes draw_outcomes(Agent &agent, sim::Episode &env, uint32_t states, uint32_t horizon);

// Draws outcomes, chooses the threshold at the agent's epsilon and sets it on the agent.
Calibration calibrate(Agent &agent, sim::Episode &env, uint32_t states, uint32_t horizon,
                      double confidence);

}  // namespace cac

#endif
