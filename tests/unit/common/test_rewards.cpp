// The rewards of docs/method.md (r1, Eq. 12; r2, Eq. 9) on cases worked out by hand (exp
// values from Python's math.exp).
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/rewards.h"

namespace cac {
namespace {

TEST(RewardBarrierDelta, HandCases) {
    // h = 0.5, h' = 0.3, alpha0 = 0.1: 0.3 - 0.9 * 0.5 = -0.15.
    EXPECT_NEAR(barrier_delta(0.5f, 0.3f, 0.1f), -0.15f, 1e-7);
    // Improving more than required earns nothing extra: 0.6 - 0.45 = 0.15 -> 0.
    EXPECT_EQ(barrier_delta(0.5f, 0.6f, 0.1f), 0.0f);
    // Already unsafe, getting worse: h = -0.2, h' = -0.3, alpha0 = 0.2: -0.3 + 0.16 = -0.14.
    EXPECT_NEAR(barrier_delta(-0.2f, -0.3f, 0.2f), -0.14f, 1e-7);
    // Unsafe but recovering fast enough: h = -0.2, h' = -0.1, alpha0 = 0.2: -0.1 + 0.16 > 0.
    EXPECT_EQ(barrier_delta(-0.2f, -0.1f, 0.2f), 0.0f);
    // A decay of exactly 1 - alpha0 is allowed (h' = 0.5 h with alpha0 = 0.5).
    EXPECT_EQ(barrier_delta(1.0f, 0.5f, 0.5f), 0.0f);
    // Never positive.
    for (float h : {-1.0f, 0.0f, 0.3f, 1.0f})
        for (float hn : {-1.0f, 0.0f, 0.3f, 1.0f}) EXPECT_LE(barrier_delta(h, hn, 0.1f), 0.0f);
}

TEST(RewardSafety, SingleBarrier) {
    const float h[] = {0.5f}, hn[] = {0.3f};
    EXPECT_NEAR(safety_reward(h, hn, 1, 0.1f), 0.8607079764250578, 1e-6);  // exp(-0.15)
    const float h2[] = {0.5f}, hn2[] = {0.6f};
    EXPECT_EQ(safety_reward(h2, hn2, 1, 0.1f), 1.0f);  // certified step
}

TEST(RewardSafety, MeanOverBarriers) {
    // deltas -0.15 and min(0.5 - 0.18, 0) = 0: (exp(-0.15) + 1) / 2.
    const float h[] = {0.5f, 0.2f}, hn[] = {0.3f, 0.5f};
    EXPECT_NEAR(safety_reward(h, hn, 2, 0.1f), 0.9303539882125289, 1e-6);
    // alpha0 = 0.2; deltas -0.5 - 0.8 = -1.3, -0.3 + 0.16 = -0.14, 0.1 - 0.32 = -0.22:
    // (exp(-1.3) + exp(-0.14) + exp(-0.22)) / 3.
    const float g[] = {1.0f, -0.2f, 0.4f}, gn[] = {-0.5f, -0.3f, 0.1f};
    EXPECT_NEAR(safety_reward(g, gn, 3, 0.2f), 0.6481362754650989, 1e-6);
}

TEST(RewardSafety, RangeAndNoBarriers) {
    // r1 is in (0, 1] even for a huge violation.
    const float h[] = {1.0f}, hn[] = {-50.0f};
    const float r = safety_reward(h, hn, 1, 0.1f);
    EXPECT_GT(r, 0.0f);
    EXPECT_LT(r, 1e-20f);
    EXPECT_EQ(safety_reward(nullptr, nullptr, 0, 0.1f), 1.0f);
}

TEST(RewardNavigation, HandCases) {
    // l = 4, l' = 3.9, beta0 = 0.1: 3.9 - 3.6 = 0.3 -> r2 = -0.3.
    EXPECT_NEAR(navigation_reward(4.0f, 3.9f, 0.1f), -0.3f, 1e-6);
    // Decreasing fast enough: 3 - 3.6 < 0 -> r2 = 0 (and +0, not -0).
    const float r = navigation_reward(4.0f, 3.0f, 0.1f);
    EXPECT_EQ(r, 0.0f);
    EXPECT_FALSE(std::signbit(r));
    // At the target, moving away: l = 0, l' = 0.25 -> -0.25.
    EXPECT_NEAR(navigation_reward(0.0f, 0.25f, 0.1f), -0.25f, 1e-7);
    // Standing still away from it: l = l' = 1, beta0 = 0.5 -> -0.5.
    EXPECT_NEAR(navigation_reward(1.0f, 1.0f, 0.5f), -0.5f, 1e-7);
    // Never positive.
    for (float l : {0.0f, 0.5f, 4.0f})
        for (float ln : {0.0f, 0.5f, 4.0f}) EXPECT_LE(navigation_reward(l, ln, 0.1f), 0.0f);
}

}  // namespace
}  // namespace cac
