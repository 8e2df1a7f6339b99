// The CAC rewards (docs/method.md), computed from barrier and Lyapunov values. They live in one
// header because the replay buffer stores the values, not the rewards, and recomputes them
// (e.g. for another alpha0): the environment loop and the buffer must use the same formulas.
#ifndef CAC_CORE_REWARDS_H
#define CAC_CORE_REWARDS_H

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace cac {

// delta_h = min(h' + (alpha0 - 1) h, 0): how far the step falls short of the discrete-time
// CBF condition h' >= (1 - alpha0) h. It is 0 for a certified step and never positive, so a
// step that improves h more than required earns nothing extra.
inline float barrier_delta(float h, float h_next, float alpha0) {
    return std::min(h_next + (alpha0 - 1.0f) * h, 0.0f);
}

// r1 = mean_i exp(delta_{h_i}) over n barriers, in (0, 1] (paper Eq. 12). The mean rather
// than a min keeps a partial reward when only some barriers are violated. With n = 0 there
// is nothing to violate, so every step is certified: r1 = 1.
inline float safety_reward(const float *h, const float *h_next, size_t n, float alpha0) {
    if (n == 0) return 1.0f;
    double sum = 0;
    for (size_t i = 0; i < n; ++i) sum += std::exp(double(barrier_delta(h[i], h_next[i], alpha0)));
    return float(sum / double(n));
}

// r2 = -max(l' + (beta0 - 1) l, 0) (paper Eq. 9): penalizes steps that decrease the Lyapunov
// function l by less than the rate beta0 asks for. Written as 0 - max(...) so a step that
// meets the rate gives +0, not -0 (which would print as "-0" in logs and JSON).
inline float navigation_reward(float l, float l_next, float beta0) {
    return 0.0f - std::max(l_next + (beta0 - 1.0f) * l, 0.0f);
}

}  // namespace cac

#endif
