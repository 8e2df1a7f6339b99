// The tanh-squashed diagonal Gaussian policy of SAC, one action component at a time.
// The actor network outputs (mu, log_std) per action dimension; log_std is clamped to
// [-20, 2]; a = tanh(mu + std * eps) with eps ~ N(0, 1) (reparameterisation), and
//   log pi(a) = sum_j [ -eps_j^2/2 - log_std_j - log(2 pi)/2 - log(1 - tanh(u_j)^2) ]
// with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), the stable form.
#ifndef CAC_CORE_SQUASHED_GAUSSIAN_H
#define CAC_CORE_SQUASHED_GAUSSIAN_H

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "core/common/vector_math.h"

namespace cac {

constexpr float kLogStdMin = -20.0f;
constexpr float kLogStdMax = 2.0f;
constexpr double kHalfLog2Pi = 0.91893853320467274178;

inline float softplus(float x) {
    return x > 20.0f ? x : std::log1p(std::exp(x));
}

struct SquashedSample {
    float action;    // tanh(u)
    float log_prob;  // this component's log-density term
    float u;         // pre-squash value
    float std;       // exp(clamped log_std)
    bool clamped;    // log_std was outside [kLogStdMin, kLogStdMax]
};

inline float clamp_log_std(float raw) {
    return raw < kLogStdMin ? kLogStdMin : (raw > kLogStdMax ? kLogStdMax : raw);
}

// The sample from its parts: ls = clamp_log_std(raw), st = exp(ls), u = mu + st eps,
// action = tanh(u), sp = softplus(-2 u), however they were computed.
inline SquashedSample assemble_sample(float raw, float ls, float st, float u, float action,
                                      float sp, float eps) {
    SquashedSample s;
    s.clamped = raw < kLogStdMin || raw > kLogStdMax;
    s.std = st;
    s.u = u;
    s.action = action;
    const float log_det = 2.0f * (0.69314718f - u - sp);
    s.log_prob = float(-0.5 * double(eps) * eps - ls - kHalfLog2Pi) - log_det;
    return s;
}

inline SquashedSample squashed_sample(float mu, float log_std_raw, float eps) {
    const float ls = clamp_log_std(log_std_raw);
    const float st = std::exp(ls);
    const float u = mu + st * eps;
    return assemble_sample(log_std_raw, ls, st, u, std::tanh(u), softplus(-2.0f * u), eps);
}

// squashed_sample for every component of a batch: out holds the actor's outputs (column j:
// mu_0 .. mu_{A-1}, log_std_0 .. log_std_{A-1}), eps and samples one value per component
// (index j A + k), logp the sum of each column's log_prob terms. The transcendental
// functions run over arrays (vector_math.h), a chunk at a time on the stack.
inline void squashed_sample_n(const float *out, int A, int B, const float *eps,
                              SquashedSample *samples, float *logp) {
    constexpr size_t kChunk = 64;
    const size_t n = size_t(A) * size_t(B);
    float ls[kChunk], st[kChunk], u[kChunk], act[kChunk], t[kChunk], sp[kChunk];
    // Component i = j A + k: mu at out[j 2A + k], the raw log_std A rows further.
    const auto mu_at = [&](size_t i) { return out[(i / A) * 2 * A + i % A]; };
    const auto raw_at = [&](size_t i) { return out[(i / A) * 2 * A + A + i % A]; };
    for (size_t i0 = 0; i0 < n; i0 += kChunk) {
        const size_t m = std::min(kChunk, n - i0);
        for (size_t q = 0; q < m; ++q) ls[q] = clamp_log_std(raw_at(i0 + q));
        exp_n(ls, st, m);
        for (size_t q = 0; q < m; ++q) {
            u[q] = mu_at(i0 + q) + st[q] * eps[i0 + q];
            t[q] = -2.0f * u[q];
        }
        tanh_n(u, act, m);
        softplus_n(t, sp, m);
        for (size_t q = 0; q < m; ++q)
            samples[i0 + q] =
                assemble_sample(raw_at(i0 + q), ls[q], st[q], u[q], act[q], sp[q], eps[i0 + q]);
    }
    for (int j = 0; j < B; ++j) {
        float lp = 0;
        for (int k = 0; k < A; ++k) lp += samples[size_t(j) * A + k].log_prob;
        logp[j] = lp;
    }
}

// Derivatives of one component's loss term  alpha * log_prob + dl_da * action  (dl_da is
// the loss's derivative with respect to the action, e.g. -dQ/da) with respect to mu and
// the raw log_std, for a fixed eps.
inline void squashed_backward(const SquashedSample &s, float eps, float alpha, float dl_da,
                              float *d_mu, float *d_log_std) {
    // d log_prob / du = 2 tanh(u) (from -log(1 - tanh^2)); du/dmu = 1, du/dlog_std = std*eps.
    const float da_du = 1.0f - s.action * s.action;
    const float dl_du = alpha * 2.0f * s.action + dl_da * da_du;
    *d_mu = dl_du;
    *d_log_std = s.clamped ? 0.0f : (-alpha + dl_du * s.std * eps);
}

}  // namespace cac

#endif
