// Certification (cac_certify): fits the safety critic to the agent's frozen deterministic
// policy on fresh rollouts, so the certificate V1(s) = Q1(s, pi_det(s)) / V_max is the
// policy's own discounted r1 return rather than an off-policy estimate of policies that
// training left behind.
#ifndef CAC_CORE_CERTIFY_H
#define CAC_CORE_CERTIFY_H

#include <cstdint>

#include "cac/cac.h"
#include "core/rl/agent.h"
#include "sim/episode.h"

namespace cac {

struct CertifyOptions {
    int horizon = 0;             // steps of a return before it bootstraps (0: gamma^h < 0.01)
    int starts = 64;             // states kept per rollout, from its start
    double branch = 0.5;         // chance that a kept state also gets a random-action branch
    int push = 30;               // a branch holds its random action 1..push steps
    int branch_keeps = 8;        // states under pi_det after a push that are kept too
    int64_t gradient_steps = 0;  // regression steps (0: 8 passes over the samples, >= 30000)
    double lr = 1e-3;            // Adam rate of the regression
};

// Parses cac_certify's options (NULL: defaults); INVALID_ARG naming the key.
CertifyOptions parse_certify_options(const char *text, double gamma);

// Collects rollouts of pi_det on env for about env_steps steps (whole rollouts), then fits
// both safety twins to their returns. The env is reset first and left mid-episode.
void certify(Agent &agent, sim::Episode &env, uint64_t env_steps, const CertifyOptions &options,
             cac_progress_fn progress, void *user);

}  // namespace cac

#endif
