// The array forms of tanh, exp, softplus and Box-Muller (vector_math.h) against scalar libm
// in double precision, over lengths that leave every size of masked tail; and the batch
// samplers built on them (Rng::normal_n, squashed_sample_n) against their scalar forms.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/common/rng.h"
#include "core/common/vector_math.h"
#include "core/nn/squashed_gaussian.h"

namespace cac {
namespace {

// |got - want| within `ulps` float spacings of want (or of the smallest normal near zero).
void expect_close(double want, float got, double ulps, const char *what, size_t i) {
    const double spacing = std::max(std::ldexp(std::fabs(want), -23), 1.2e-38);
    EXPECT_LE(std::fabs(got - want), ulps * spacing)
        << what << " at " << i << ": " << got << " vs " << want;
}

std::vector<float> test_inputs(size_t n, double lo, double hi, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> x(n);
    for (auto &v : x) v = float(rng.uniform(lo, hi));
    return x;
}

TEST(VectorMath, ElementwiseFunctionsMatchLibm) {
    for (size_t n : {1u, 15u, 16u, 17u, 31u, 64u, 100u}) {
        std::vector<float> x = test_inputs(n, -12.0, 12.0, n), y(n + 1, 7.0f);
        x[0] = 0.0f;
        tanh_n(x.data(), y.data(), n);
        for (size_t i = 0; i < n; ++i) expect_close(std::tanh(double(x[i])), y[i], 4, "tanh", i);
        EXPECT_EQ(y[n], 7.0f) << "tanh_n wrote past n = " << n;
        exp_n(x.data(), y.data(), n);
        for (size_t i = 0; i < n; ++i) expect_close(std::exp(double(x[i])), y[i], 4, "exp", i);
        EXPECT_EQ(y[n], 7.0f) << "exp_n wrote past n = " << n;
    }
    // softplus over its whole range, the switch to x at 20 and overflowing exp included.
    const std::vector<float> x = {-100.0f, -20.0f, -3.5f,  -1e-3f, 0.0f,  0.7f,  5.0f,
                                  19.99f,  20.0f,  20.01f, 45.0f,  89.0f, 200.0f};
    std::vector<float> y(x.size());
    softplus_n(x.data(), y.data(), x.size());
    for (size_t i = 0; i < x.size(); ++i) {
        const double xd = x[i];
        const double want = xd > 20.0 ? xd : std::log1p(std::exp(xd));
        expect_close(want, y[i], 4, "softplus", i);
    }
}

TEST(VectorMath, BoxMullerMatchesTheScalarFormula) {
    Rng rng(3);
    const size_t n = 21;
    std::vector<double> u1(n), u2(n), y(n);
    for (size_t i = 0; i < n; ++i) u1[i] = rng.uniform() + 1e-300, u2[i] = rng.uniform();
    u1[0] = 1e-300, u2[0] = 0.0;  // the largest radius; cos(0)
    u1[1] = 1.0 - 1e-16, u2[1] = 0.25;
    box_muller_n(u1.data(), u2.data(), y.data(), n);
    for (size_t i = 0; i < n; ++i) {
        const double want = std::sqrt(-2.0 * std::log(u1[i])) * std::cos(6.283185307179586 * u2[i]);
        EXPECT_NEAR(y[i], want, 1e-12 * std::max(1.0, std::fabs(want)) + 1e-14) << i;
    }
}

// normal_n draws the uniforms normal() draws, in its order: the same values to float
// precision and the same generator state after.
TEST(VectorMath, NormalNDrawsWhatNormalDraws) {
    for (size_t n : {1u, 63u, 64u, 65u, 200u}) {
        Rng a(11), b(11);
        std::vector<float> batch(n);
        a.normal_n(batch.data(), n);
        for (size_t i = 0; i < n; ++i) expect_close(b.normal(), batch[i], 1, "normal", i);
        EXPECT_EQ(a.next_u64(), b.next_u64()) << "n = " << n;
    }
}

TEST(VectorMath, BatchSquashedSamplesMatchTheScalarOnes) {
    const int A = 3, B = 30;
    Rng rng(5);
    std::vector<float> out(size_t(2 * A) * B), eps(size_t(A) * B), logp(B);
    for (auto &v : out) v = float(rng.uniform(-3, 3));
    for (auto &v : eps) v = float(rng.normal());
    out[A] = -25.0f, out[2 * A + A + 1] = 4.0f;  // log_std clamped below and above
    std::vector<SquashedSample> s(eps.size());
    squashed_sample_n(out.data(), A, B, eps.data(), s.data(), logp.data());
    for (int j = 0; j < B; ++j) {
        double lp = 0;
        for (int k = 0; k < A; ++k) {
            const size_t i = size_t(j) * A + k;
            const float *col = &out[size_t(j) * 2 * A];
            const SquashedSample r = squashed_sample(col[k], col[A + k], eps[i]);
            EXPECT_EQ(s[i].clamped, r.clamped) << i;
            EXPECT_NEAR(s[i].std, r.std, 1e-6 * r.std) << i;
            EXPECT_NEAR(s[i].u, r.u, 1e-5 * (1 + std::fabs(r.u))) << i;
            EXPECT_NEAR(s[i].action, r.action, 1e-6) << i;
            EXPECT_NEAR(s[i].log_prob, r.log_prob, 1e-4 * (1 + std::fabs(r.log_prob))) << i;
            lp += s[i].log_prob;
        }
        EXPECT_NEAR(logp[j], lp, 1e-4 * (1 + std::fabs(lp))) << j;
    }
}

}  // namespace
}  // namespace cac
