// The continuous cart-pole of docs/method.md ("The built-in environments"): Gymnasium's
// CartPole dynamics and explicit Euler step, with the force scaled by a continuous action in
// [-1, 1], two barriers (cart position and pole angle) and a Lyapunov function for driving
// the cart to a target position.
#ifndef CAC_SIM_CARTPOLE_H
#define CAC_SIM_CARTPOLE_H

#include <memory>
#include <string>

#include "core/common/options.h"
#include "sim/env.h"

namespace cac {
namespace sim {

struct CartPoleParams {
    uint32_t max_steps = 500;
    double force_mag = 10.0;
    double gravity = 9.8;
    double masscart = 1.0;
    double masspole = 0.1;
    double length = 0.5;  // half the pole length, as in Gymnasium
    double tau = 0.02;    // seconds per step
    double x_threshold = 2.4;
    double theta_threshold_deg = 12.0;
    double reset_scale = 0.8;  // reset draws x, theta over this fraction of the safe ranges
    double reset_velocity = 0.05;
    double target_x = 2.0;
    double target_tolerance = 0.2;
};

class CartPole : public Env {
  public:
    explicit CartPole(const CartPoleParams &params);

    size_t obs_dim() const override { return 4; }
    size_t act_dim() const override { return 1; }
    size_t n_barriers() const override { return 2; }
    uint32_t max_episode_steps() const override { return params_.max_steps; }
    void reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) override;
    StepOutcome step(const float *action, float *next_obs, float *barrier,
                     float *lyapunov) override;
    std::string describe() const override;
    EnvKind kind() const override { return EnvKind::cartpole; }
    // The angle in radians spans a range about ten times narrower than the position: the
    // scale stretches it to the position's, so the networks see both at once.
    std::vector<double> observation_scale() const override;
    // l = (x - target)^2 is largest at the wall farther from the target.
    double max_safe_lyapunov() const override;
    // 0.5: l is the squared distance to the target, and the rewards see the distance, since
    // near the target a square is below what the critics resolve (docs/design.md).
    double lyapunov_power() const override { return 0.5; }
    // Table I's 200k stage-2 steps: at a constant rate the policy goes on moving with the
    // critics' noise after it reaches the target and can leave the band late (docs/stage2-step.md).
    int64_t stage2_rate_decay() const override { return 200000; }
    // Between Table I's evaluations the last policy swings between safe and failing on every
    // episode, unseen by Q1 on replayed states (docs/stage2-step.md): the gate tests it on
    // the environment itself.
    int64_t stage2_gate_episodes() const override { return 50; }

    // The restorable state is (x, v, theta, omega); a state beyond the thresholds (one that
    // terminates) is outside the world.
    size_t state_size() const override { return 4; }
    void get_state(double *state) const override;
    void set_state(const double *state, float *obs, float *barrier, float *lyapunov) override;

    // For tests and hosts that start from a chosen state: s = (x, v, theta, omega).
    void set_state(const double s[4]);
    const double *state() const { return s_; }
    // Fills the observation, barriers and Lyapunov value of the current state.
    void observe(float *obs, float *barrier, float *lyapunov) const;

    const CartPoleParams &params() const { return params_; }
    double theta_threshold() const { return theta_threshold_; }  // radians

  private:
    CartPoleParams params_;
    double theta_threshold_;
    double s_[4] = {0, 0, 0, 0};  // x, v, theta, omega; double so long episodes do not drift
};

// Reads the cartpole keys of include/cac/cac.h from `options` (leaves finish() to the
// caller, who may read more keys). Throws cac::Error(CAC_ERR_INVALID_ARG) naming the key.
CartPoleParams cartpole_params(Options &options);
std::unique_ptr<Env> make_cartpole(Options &options);

}  // namespace sim
}  // namespace cac

#endif
