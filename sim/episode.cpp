#include "sim/episode.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/common/rewards.h"
#include "sim/json.h"

namespace cac {
namespace sim {
namespace {

constexpr double kMaxHalf = 4294967295.0;  // 2^32 - 1

const char *kNoState =
    "env: this environment has no state (a host environment has one after "
    "cac_env_set_state_callbacks)";

// A 64-bit word as its low and high 32 bits, each exact in a double.
void split_word(uint64_t w, double *out) {
    out[0] = double(uint32_t(w));
    out[1] = double(w >> 32);
}

void require_finite_state(const double *state, size_t n) {
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(state[i]))
            fail(CAC_ERR_NONFINITE, "state[" + std::to_string(i) + "] is " +
                                        (std::isnan(state[i]) ? "NaN" : "infinite"));
}

void require_kind(double tag, EnvKind kind) {
    const uint32_t want = uint32_t(kind);
    if (tag != double(want))
        fail(CAC_ERR_INVALID_ARG, "state kind: " + json_number(tag) +
                                      " is not this environment's kind tag (" +
                                      std::to_string(want) + ", " + env_kind_name(kind) + ")");
}

}  // namespace

Episode::Episode(std::unique_ptr<Env> env, uint64_t seed, double alpha0, double beta0)
    : env_(std::move(env)), rng_(seed), alpha0_(alpha0), beta0_(beta0) {
    h_.resize(env_->n_barriers());
    prev_h_.resize(env_->n_barriers());
    restored_h_.resize(env_->n_barriers());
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

size_t Episode::state_size() const {
    const size_t n = env_->state_size();
    return n == 0 ? 0 : kStateHeader + n;
}

void Episode::get_state(double *state) const {
    if (state_size() == 0) fail(CAC_ERR_BAD_STATE, kNoState);
    // The environment's part first: a host callback that fails then leaves the rest alone.
    env_->get_state(state + kStateHeader);
    state[0] = double(uint32_t(env_->kind()));
    state[1] = double(kStateVersion);
    state[2] = running_ ? 1.0 : 0.0;
    state[3] = double(steps_);
    const uint64_t *w = rng_.state();
    for (int k = 0; k < 4; ++k) split_word(w[k], state + kStateRng + 2 * k);
}

void Episode::check_header(const double *state, uint64_t words[4]) const {
    require_kind(state[0], env_->kind());
    if (state[1] != double(kStateVersion))
        fail(CAC_ERR_INVALID_ARG, "state version: " + json_number(state[1]) +
                                      " is not this library's layout version (" +
                                      std::to_string(kStateVersion) + ")");
    require_count(state[2], 1, "running");
    require_count(state[3], double(env_->max_episode_steps()), "steps");
    for (int k = 0; k < 4; ++k) {
        const std::string name = "rng[" + std::to_string(k) + "]";
        const uint64_t lo =
            require_count(state[kStateRng + 2 * k], kMaxHalf, (name + ".low").c_str());
        const uint64_t hi =
            require_count(state[kStateRng + 2 * k + 1], kMaxHalf, (name + ".high").c_str());
        words[k] = lo | (hi << 32);
    }
    // xoshiro256** never leaves the all-zero state, and never reaches it.
    if ((words[0] | words[1] | words[2] | words[3]) == 0)
        fail(CAC_ERR_INVALID_ARG, "state rng: all zero, which is not a generator state");
}

void Episode::set_state(const double *state, size_t len, float *obs) {
    const size_t n = state_size();
    if (n == 0) fail(CAC_ERR_BAD_STATE, kNoState);
    if (len != n)
        fail(CAC_ERR_SIZE_MISMATCH, "len: " + std::to_string(len) +
                                        " values, this environment's state has " +
                                        std::to_string(n));
    require_finite_state(state, len);
    uint64_t words[4];
    check_header(state, words);
    float l = 0;
    env_->set_state(state + kStateHeader, obs, restored_h_.data(), &l);
    // From here the environment holds the new state; if a host callback wrote NaN, the
    // episode counts as ended, as after a failing step.
    running_ = false;
    require_finite(obs, env_->obs_dim(), "environment: restored observation", CAC_ERR_INTERNAL);
    require_finite(restored_h_.data(), restored_h_.size(), "environment: restored barrier",
                   CAC_ERR_INTERNAL);
    require_finite(&l, 1, "environment: restored lyapunov", CAC_ERR_INTERNAL);
    rng_.set_state(words);
    steps_ = uint32_t(state[3]);
    h_ = restored_h_;
    prev_h_ = restored_h_;
    l_ = prev_l_ = l;
    running_ = state[2] != 0;
}

}  // namespace sim
}  // namespace cac
