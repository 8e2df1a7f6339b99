// Episode bookkeeping shared by every environment: the episode seeds drawn from the
// environment's seed, the step count and time limit, the rewards r1/r2 from the barrier and
// Lyapunov values, and the safety flags. It keeps the barrier and Lyapunov values of the
// current state so a trainer can store both ends of each transition.
#ifndef CAC_SIM_EPISODE_H
#define CAC_SIM_EPISODE_H

#include <memory>
#include <string>
#include <vector>

#include "core/common/rng.h"
#include "sim/env.h"

namespace cac {
namespace sim {

struct StepInfo {
    float r1 = 0, r2 = 0, barrier = 0, lyapunov = 0;
    bool terminated = false, truncated = false, unsafe = false, collided = false;
    bool goal_reached = false;
};

class Episode {
  public:
    // alpha0/beta0 are used only for the rewards reported in StepInfo.
    Episode(std::unique_ptr<Env> env, uint64_t seed, double alpha0, double beta0);

    Env &env() { return *env_; }
    const Env &env() const { return *env_; }
    size_t obs_dim() const { return env_->obs_dim(); }
    size_t act_dim() const { return env_->act_dim(); }
    size_t n_barriers() const { return env_->n_barriers(); }

    // Starts an episode (seed drawn from this environment's generator); fills obs.
    void reset(float *obs);
    // Needs a running episode (else BAD_STATE); action must be finite.
    StepInfo step(const float *action, float *next_obs);

    // The whole state: a header of kStateHeader values (environment kind, layout version,
    // running flag, step count, then the episode RNG's four words, each as its low and high
    // 32 bits) then the environment's own state. 0 when the environment has no state.
    static constexpr size_t kStateHeader = 12;
    static constexpr size_t kStateRng = 4;  // where the RNG's words begin in the header
    static constexpr uint32_t kStateVersion = 1;
    size_t state_size() const;
    void get_state(double *state) const;  // state_size() values; BAD_STATE without state
    // Validates (SIZE_MISMATCH, NONFINITE, INVALID_ARG naming the entry; nothing changes on
    // failure) and restores a state from get_state of an environment of the same kind and
    // options; fills obs. The episode then goes on from there, bit for bit.
    void set_state(const double *state, size_t len, float *obs);
    // Lets a running episode go on past the time limit: the step count restarts at 0. For
    // certification and calibration rollouts, whose horizon is their own.
    void restart_clock() { steps_ = 0; }
    // Reseeds the generator the episode seeds come from (the stage-2 gate draws its test
    // starts from a stream apart from training's, then restores the state).
    void reseed(uint64_t seed) { rng_.reseed(seed); }

    bool running() const { return running_; }
    uint32_t steps() const { return steps_; }
    // Barrier and Lyapunov values of the state before the last step and of the current one.
    const float *prev_barrier() const { return prev_h_.data(); }
    const float *barrier() const { return h_.data(); }
    float prev_lyapunov() const { return prev_l_; }
    float lyapunov() const { return l_; }

    // What made this environment: "NAME:key=value;..." with every option at its effective
    // value for a built-in one, "custom" for a host's. Agents record it when they train.
    const std::string &spec() const { return spec_; }
    void set_spec(std::string spec) { spec_ = std::move(spec); }

  private:
    // Throws unless the header can be restored into this episode; returns the RNG words.
    void check_header(const double *state, uint64_t words[4]) const;

    std::unique_ptr<Env> env_;
    Rng rng_;
    double alpha0_, beta0_;
    std::vector<float> h_, prev_h_;
    std::vector<float> restored_h_;  // set_state's barrier until the state is accepted
    float l_ = 0, prev_l_ = 0;
    uint32_t steps_ = 0;
    bool running_ = false;
    std::string spec_ = "custom";
};

}  // namespace sim
}  // namespace cac

#endif
