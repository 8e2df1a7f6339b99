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

#include "core/vector_math.h"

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

inline SquashedSample squashed_sample(float mu, float log_std_raw, float eps) {
    SquashedSample s;
    s.clamped = log_std_raw < kLogStdMin || log_std_raw > kLogStdMax;
    const float ls = log_std_raw < kLogStdMin
                         ? kLogStdMin
                         : (log_std_raw > kLogStdMax ? kLogStdMax : log_std_raw);
    s.std = std::exp(ls);
    s.u = mu + s.std * eps;
    s.action = std::tanh(s.u);
    const float log_det = 2.0f * (0.69314718f - s.u - softplus(-2.0f * s.u));
    s.log_prob = float(-0.5 * double(eps) * eps - ls - kHalfLog2Pi) - log_det;
    return s;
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
    for (size_t i0 = 0; i0 < n; i0 += kChunk) {
        const size_t m = std::min(kChunk, n - i0);
        for (size_t q = 0; q < m; ++q) {
            const size_t i = i0 + q, j = i / size_t(A), k = i % size_t(A);
            const float raw = out[j * 2 * A + A + k];
            ls[q] = raw < kLogStdMin ? kLogStdMin : (raw > kLogStdMax ? kLogStdMax : raw);
        }
        exp_n(ls, st, m);
        for (size_t q = 0; q < m; ++q) {
            const size_t i = i0 + q, j = i / size_t(A), k = i % size_t(A);
            u[q] = out[j * 2 * A + k] + st[q] * eps[i];
            t[q] = -2.0f * u[q];
        }
        tanh_n(u, act, m);
        softplus_n(t, sp, m);
        for (size_t q = 0; q < m; ++q) {
            const size_t i = i0 + q, j = i / size_t(A), k = i % size_t(A);
            SquashedSample &s = samples[i];
            const float raw = out[j * 2 * A + A + k];
            s.clamped = raw < kLogStdMin || raw > kLogStdMax;
            s.std = st[q];
            s.u = u[q];
            s.action = act[q];
            const float log_det = 2.0f * (0.69314718f - u[q] - sp[q]);
            s.log_prob = float(-0.5 * double(eps[i]) * eps[i] - ls[q] - kHalfLog2Pi) - log_det;
        }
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
