// What each stored transition gives the critics' targets: its reward for each critic family,
// whether the target bootstraps past it, and the value an unsafe ending adds.
#include "core/common/rewards.h"
#include "core/rl/agent.h"

namespace cac {

void Agent::store_rewards(size_t first, size_t last) {
    const int families = config_.tradeoff ? 1 : 2;
    // The rewards grow with the buffer's storage, not to its capacity at once.
    for (int f = 0; f < families; ++f)
        if (reward_[f].size() < buffer_.rows()) reward_[f].resize(buffer_.rows());
    for (size_t i = first; i < last; ++i)
        for (int f = 0; f < families; ++f) reward_[f][i] = transition_reward(f, i);
}

float Agent::transition_reward(int family, size_t i) const {
    // Only the reward the family needs: store_rewards asks once per family and transition.
    const auto r2 = [&] {
        return navigation_reward(float(config_.navigation_lyapunov(buffer_.lyapunov(i))),
                                 float(config_.navigation_lyapunov(buffer_.next_lyapunov(i))),
                                 float(config_.beta0));
    };
    if (family == 1) return r2();
    const float r1 = safety_reward(buffer_.barrier(i), buffer_.next_barrier(i),
                                   size_t(buffer_.n_barriers()), float(config_.alpha0));
    if (config_.tradeoff)
        return float(config_.tradeoff_x) * r1 + float(1.0 - config_.tradeoff_x) * r2();
    return r1;
}

// Whether critic family's target continues past transition i: always but at a termination;
// for the safety critic also at a termination in a safe state (safe_termination_bootstraps).
bool Agent::bootstraps(int family, size_t i) const {
    if (!buffer_.terminated(i)) return true;
    if (family != 0 || config_.tradeoff || !config_.safe_termination_bootstraps) return false;
    if (buffer_.ending(i) == ReplayBuffer::kTimeLimit) return false;  // terminal by choice
    return buffer_.next_safe(i);
}

float Agent::terminal_value(int family, size_t i) const {
    if (!config_.unsafe_terminal_value || !buffer_.terminated(i) || buffer_.next_safe(i))
        return 0.0f;
    // The Lyapunov function stays at l(s') forever: r2 = -beta0 l(s') at every later step.
    const double l = config_.unsafe_terminal_lyapunov >= 0 ? config_.unsafe_terminal_lyapunov
                                                           : double(buffer_.next_lyapunov(i));
    const double stay = -config_.beta0 * config_.navigation_lyapunov(l) / (1.0 - config_.gamma);
    if (family == 1) return float(stay);
    return config_.tradeoff ? float((1.0 - config_.tradeoff_x) * stay) : 0.0f;
}

}  // namespace cac
