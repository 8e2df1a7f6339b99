// The one interface every environment implements: built-in simulators and host callbacks.
// An environment only knows its dynamics, barriers and Lyapunov function; episode
// bookkeeping (time limit, rewards, safety flags) lives in sim/episode.h so it is the same
// for all of them.
#ifndef CAC_SIM_ENV_H
#define CAC_SIM_ENV_H

#include <cstddef>
#include <cstdint>
#include <string>

namespace cac {
namespace sim {

struct StepOutcome {
    bool terminated = false;    // the episode ends here (no bootstrap)
    bool collided = false;      // physical contact
    bool goal_reached = false;  // the task's goal (cart-pole: inside the target at this step)
};

class Env {
  public:
    virtual ~Env() = default;
    virtual size_t obs_dim() const = 0;
    virtual size_t act_dim() const = 0;
    virtual size_t n_barriers() const = 0;
    virtual uint32_t max_episode_steps() const = 0;
    // Starts an episode drawn from `seed`; fills obs (obs_dim), barrier (n_barriers) and
    // *lyapunov. Throws cac::Error on failure.
    virtual void reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) = 0;
    // Advances one step with an action of act_dim values (already finite).
    virtual StepOutcome step(const float *action, float *next_obs, float *barrier,
                             float *lyapunov) = 0;
    // JSON object describing the layout and current pose.
    virtual std::string describe() const = 0;

    // The environment's own state as doubles (pose, velocities, layout, goal, whatever its
    // step depends on): state_size() values, 0 when it has none (a host environment without
    // state callbacks). The episode bookkeeping (step count, episode RNG) is Episode's.
    virtual size_t state_size() const { return 0; }
    // Fills state_size() values. Only called when state_size() > 0.
    virtual void get_state(double *state) const;
    // Validates state (state_size() values, already finite) and restores it, filling obs,
    // barrier and lyapunov as reset does. Throws cac::Error(CAC_ERR_INVALID_ARG) naming the
    // entry for a state outside the world, changing nothing.
    virtual void set_state(const double *state, float *obs, float *barrier, float *lyapunov);
};

}  // namespace sim
}  // namespace cac

#endif
