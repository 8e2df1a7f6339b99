// The tanh-squashed Gaussian: its log-density integrates to one over (-1, 1) and equals the
// change-of-variables density; its derivatives match finite differences.
#include <gtest/gtest.h>

#include <cmath>

#include "core/nn/squashed_gaussian.h"

namespace cac {
namespace {

// Density of a = tanh(u), u ~ N(mu, std^2), at a, via log pi from squashed_sample with the
// eps that produces a.
double density(float mu, float log_std, double a) {
    const double u = std::atanh(a);
    const double std_ = std::exp(double(log_std));
    const float eps = float((u - mu) / std_);
    return std::exp(double(squashed_sample(mu, log_std, eps).log_prob));
}

TEST(SquashedGaussian, DensityIntegratesToOne) {
    const float cases[][2] = {{0.0f, 0.0f}, {0.5f, -1.0f}, {-1.2f, 0.3f}, {2.0f, -0.5f}};
    for (const auto &c : cases) {
        // Integrate over u instead of a (a = tanh u, da = (1 - a^2) du) to avoid the endpoint
        // singularities; midpoint rule over +-12 standard deviations.
        const double std_ = std::exp(double(c[1]));
        const int n = 200000;
        const double lo = c[0] - 12 * std_, hi = c[0] + 12 * std_, du = (hi - lo) / n;
        double total = 0;
        for (int i = 0; i < n; ++i) {
            const double u = lo + (i + 0.5) * du;
            const double a = std::tanh(u);
            if (std::fabs(a) >= 1.0) continue;
            total += density(c[0], c[1], a) * (1 - a * a) * du;
        }
        EXPECT_NEAR(total, 1.0, 2e-3) << "mu " << c[0] << " log_std " << c[1];
    }
}

TEST(SquashedGaussian, MatchesChangeOfVariables) {
    const float mu = 0.3f, log_std = -0.4f, eps = 0.7f;
    const SquashedSample s = squashed_sample(mu, log_std, eps);
    const double std_ = std::exp(double(log_std));
    const double u = mu + std_ * eps;
    const double gauss = std::exp(-0.5 * eps * eps) / (std_ * std::sqrt(2 * M_PI));
    const double ref = std::log(gauss / (1 - std::tanh(u) * std::tanh(u)));
    EXPECT_NEAR(s.log_prob, ref, 1e-5);
    EXPECT_NEAR(s.action, std::tanh(u), 1e-6);
}

TEST(SquashedGaussian, LogStdIsClamped) {
    const SquashedSample hi = squashed_sample(0.0f, 5.0f, 0.5f);
    EXPECT_TRUE(hi.clamped);
    EXPECT_NEAR(hi.std, std::exp(2.0f), 1e-5);
    const SquashedSample lo = squashed_sample(0.0f, -30.0f, 0.5f);
    EXPECT_TRUE(lo.clamped);
    EXPECT_NEAR(lo.std, std::exp(-20.0f), 1e-12);
    float dmu, dls;
    squashed_backward(hi, 0.5f, 0.2f, 1.0f, &dmu, &dls);
    EXPECT_EQ(dls, 0.0f);
}

TEST(SquashedGaussian, BackwardMatchesFiniteDifferences) {
    // Loss = alpha log pi + c * a, for fixed eps; derivatives in mu and log_std.
    const float alpha = 0.3f, c = -1.7f;
    const float cases[][3] = {{0.2f, -0.5f, 0.8f}, {-1.0f, 0.1f, -1.3f}, {0.9f, -2.0f, 0.05f}};
    for (const auto &k : cases) {
        const float mu = k[0], ls = k[1], eps = k[2];
        auto loss = [&](double m, double l) {
            const SquashedSample s = squashed_sample(float(m), float(l), eps);
            return double(alpha) * s.log_prob + double(c) * s.action;
        };
        float dmu, dls;
        squashed_backward(squashed_sample(mu, ls, eps), eps, alpha, c, &dmu, &dls);
        const double h = 1e-3;
        EXPECT_NEAR(dmu, (loss(mu + h, ls) - loss(mu - h, ls)) / (2 * h), 2e-3);
        EXPECT_NEAR(dls, (loss(mu, ls + h) - loss(mu, ls - h)) / (2 * h), 2e-3);
    }
}

TEST(SquashedGaussian, StableForLargePreactivations) {
    const SquashedSample s = squashed_sample(30.0f, -20.0f, 0.0f);
    EXPECT_TRUE(std::isfinite(s.log_prob));
    EXPECT_FLOAT_EQ(s.action, 1.0f);
}

}  // namespace
}  // namespace cac
