// Adam against steps computed by hand from the published update rule (PyTorch's form).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/nn/adam.h"

namespace cac {
namespace {

TEST(Adam, FirstStepMovesByLearningRateTimesSign) {
    // After one step mhat = g and vhat = g^2, so the step is lr * g / (|g| + eps).
    Adam adam(3, AdamConfig{0.1, 0.9, 0.999, 1e-8});
    float p[3] = {1.0f, -2.0f, 0.5f};
    const float g[3] = {0.3f, -4.0f, 1e-3f};
    adam.step(p, g);
    EXPECT_NEAR(p[0], 1.0 - 0.1 * 0.3 / (0.3 + 1e-8), 1e-6);
    EXPECT_NEAR(p[1], -2.0 + 0.1 * 4.0 / (4.0 + 1e-8), 1e-6);
    EXPECT_NEAR(p[2], 0.5 - 0.1 * 1e-3 / (1e-3 + 1e-8), 1e-6);
}

TEST(Adam, ThreeStepsMatchHandComputation) {
    const double lr = 0.01, b1 = 0.9, b2 = 0.999, eps = 1e-8;
    Adam adam(1, AdamConfig{lr, b1, b2, eps});
    float p = 0.7f;
    const double grads[3] = {0.5, -0.2, 0.1};
    double m = 0, v = 0, ref = 0.7;
    for (int t = 1; t <= 3; ++t) {
        const float g = float(grads[t - 1]);
        adam.step(&p, &g);
        m = b1 * m + (1 - b1) * grads[t - 1];
        v = b2 * v + (1 - b2) * grads[t - 1] * grads[t - 1];
        const double mhat = m / (1 - std::pow(b1, t)), vhat = v / (1 - std::pow(b2, t));
        ref -= lr * mhat / (std::sqrt(vhat) + eps);
        EXPECT_NEAR(p, ref, 1e-6) << "step " << t;
    }
    EXPECT_EQ(adam.steps(), 3u);
    // Hand values of the moments after three steps.
    EXPECT_NEAR(adam.m()[0], 0.9 * (0.9 * 0.05 - 0.02) + 0.01, 1e-7);
}

// step_and_average is step() followed by the Polyak step, bit for bit.
TEST(Adam, StepAndAverageIsAStepThenPolyak) {
    const size_t n = 37;
    Adam a(n, AdamConfig{}), b(n, AdamConfig{});
    std::vector<float> pa(n), pb(n), ta(n), tb(n), g(n);
    for (size_t i = 0; i < n; ++i) {
        pa[i] = pb[i] = 0.1f * float(i) - 1.0f;
        ta[i] = tb[i] = 0.05f * float(i);
    }
    const float tau = 0.005f;
    for (int t = 0; t < 3; ++t) {
        for (size_t i = 0; i < n; ++i) g[i] = std::sin(float(i + 7 * t));
        a.step_and_average(pa.data(), g.data(), ta.data(), tau);
        b.step(pb.data(), g.data());
        for (size_t i = 0; i < n; ++i) tb[i] += tau * (pb[i] - tb[i]);
        EXPECT_EQ(pa, pb) << "step " << t;
        EXPECT_EQ(ta, tb) << "step " << t;
    }
}

TEST(Adam, ZeroGradientLeavesParametersAlone) {
    Adam adam(2, AdamConfig{});
    float p[2] = {1.5f, -0.25f};
    const float g[2] = {0.0f, 0.0f};
    adam.step(p, g);
    EXPECT_EQ(p[0], 1.5f);
    EXPECT_EQ(p[1], -0.25f);
}

}  // namespace
}  // namespace cac
