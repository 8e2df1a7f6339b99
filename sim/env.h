// The one interface every environment implements: built-in simulators and host callbacks.
// An environment only knows its dynamics, barriers and Lyapunov function; episode
// bookkeeping (time limit, rewards, safety flags) lives in sim/episode.h so it is the same
// for all of them.
#ifndef CAC_SIM_ENV_H
#define CAC_SIM_ENV_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cac {
namespace sim {

// The first entry of Episode's state: a fixed number per kind of environment, so that a
// state is never restored into an environment of another kind.
enum class EnvKind : uint32_t { cartpole = 1, auv_pool = 2, custom = 3 };
const char *env_kind_name(EnvKind kind);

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
    // Environments outside the built-ins are host environments, whatever their class.
    virtual EnvKind kind() const { return EnvKind::custom; }

    // What the environment knows of its own scales, for the agent keys left at auto
    // (core/rl/agent_config.h): a factor per observation entry that brings the entries to
    // comparable ranges (empty: none known), the largest Lyapunov value over the safe set
    // (negative: not known), the power of l the navigation rewards should see (1: l), and
    // the stage-2 rate's schedule.
    virtual std::vector<double> observation_scale() const { return {}; }
    virtual double max_safe_lyapunov() const { return -1.0; }
    virtual double lyapunov_power() const { return 1.0; }
    // The stage-2 gradient steps over which the actor's rate should fall to 0 (0: keep it
    // constant, the paper's).
    virtual int64_t stage2_rate_decay() const { return 0; }
    // Test episodes of cac_train's stage-2 safety gate (0: none, the paper's training).
    virtual int64_t stage2_gate_episodes() const { return 0; }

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

// Checks of restored state entries, for every environment's set_state. `name` names the
// entry in the message of the cac::Error(CAC_ERR_INVALID_ARG) thrown when the check fails.
// |value| <= bound.
void require_within(double value, double bound, const char *name, const char *what);
// An integer in [0, max]; returns it.
uint64_t require_count(double value, double max, const char *name);
// A value the observation can carry: finite once rounded to float.
void require_float_range(double value, const char *name);

}  // namespace sim
}  // namespace cac

#endif
