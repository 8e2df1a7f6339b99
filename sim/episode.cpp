#include "sim/episode.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/finite.h"
#include "core/rewards.h"

namespace cac {
namespace sim {
Episode::Episode(std::unique_ptr<Env> env, uint64_t seed, double alpha0, double beta0)
    : env_(std::move(env)), rng_(seed), alpha0_(alpha0), beta0_(beta0) {
    h_.resize(env_->n_barriers());
    prev_h_.resize(env_->n_barriers());
}

void Episode::reset(float *obs) {
    running_ = false;
    env_->reset(rng_.next_u64(), obs, h_.data(), &l_);
    require_finite(obs, env_->obs_dim(), "environment: reset observation", CAC_ERR_INTERNAL);
    require_finite(h_.data(), h_.size(), "environment: reset barrier", CAC_ERR_INTERNAL);
    require_finite(&l_, 1, "environment: reset lyapunov", CAC_ERR_INTERNAL);
    prev_h_ = h_;
    prev_l_ = l_;
    steps_ = 0;
    running_ = true;
}

StepInfo Episode::step(const float *action, float *next_obs) {
    if (!running_)
        fail(CAC_ERR_BAD_STATE,
             "env: no running episode (call cac_env_reset first, and again "
             "after an episode terminates or is truncated)");
    // Until the step succeeds the episode counts as ended, so a failing host callback cannot
    // leave half-updated values that look valid.
    running_ = false;
    std::swap(prev_h_, h_);
    prev_l_ = l_;
    const StepOutcome o = env_->step(action, next_obs, h_.data(), &l_);
    require_finite(next_obs, env_->obs_dim(), "environment: step observation", CAC_ERR_INTERNAL);
    require_finite(h_.data(), h_.size(), "environment: step barrier", CAC_ERR_INTERNAL);
    require_finite(&l_, 1, "environment: step lyapunov", CAC_ERR_INTERNAL);
    ++steps_;
    StepInfo info;
    info.r1 = safety_reward(prev_h_.data(), h_.data(), h_.size(), float(alpha0_));
    info.r2 = navigation_reward(prev_l_, l_, float(beta0_));
    info.barrier = h_.empty() ? 0.0f : *std::min_element(h_.begin(), h_.end());
    info.lyapunov = l_;
    info.unsafe = !h_.empty() && info.barrier < 0.0f;
    info.collided = o.collided;
    info.goal_reached = o.goal_reached;
    info.terminated = o.terminated;
    info.truncated = !o.terminated && steps_ >= env_->max_episode_steps();
    running_ = !(info.terminated || info.truncated);
    return info;
}

}  // namespace sim
}  // namespace cac
