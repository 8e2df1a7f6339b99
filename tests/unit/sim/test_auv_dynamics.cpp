// The auv_pool dynamics: speed and yaw-rate tracking within their limits, clipping, and one
// step worked by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "auv_geometry_reference.h"
#include "auv_pool_fixtures.h"
#include "core/common/error.h"
#include "core/common/options.h"
#include "core/common/rng.h"
#include "sim/auv_pool.h"
#include "sim/auv_world.h"
#include "sim/registry.h"

namespace cac {
namespace sim {
namespace {

using namespace reference;

// ---------------------------------------------------------------------------------------
// 4. Dynamics.

TEST(AuvDynamics, SpeedRisesToReferenceWithinTheAccelerationLimit) {
    AuvPool env(params_with_obstacles(0));
    env.set_layout({}, 4.5, 4.5);
    AuvState s;
    s.x = -4;
    s.y = 0;
    s.yaw = 0;
    s.speed_error = 0.9;  // at rest, commanded to 0.9, as reset leaves it
    env.set_state(s);
    const double dt = 1.0 / 30.0;
    std::vector<float> obs(env.obs_dim());
    float bar, lyap;
    const float a = 0;
    double max_accel = 0, prev = 0;
    for (int k = 0; k < 200; ++k) {
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_FALSE(out.collided) << k;
        const AuvState &n = env.state();
        max_accel = std::max(max_accel, std::abs(n.speed - prev) / dt);
        prev = n.speed;
        // Heading straight: nothing turns, to the bit.
        EXPECT_EQ(n.yaw, 0.0);
        EXPECT_EQ(n.yaw_rate, 0.0);
        EXPECT_EQ(n.y, 0.0);
    }
    EXPECT_LE(max_accel, 1.0 + 1e-9);
    EXPECT_GE(max_accel, 1.0 - 1e-9);  // it starts saturated
    EXPECT_NEAR(env.state().speed, 0.9, 1e-3);
    EXPECT_NEAR(obs[10], env.state().speed / 0.9, 1e-6);
    EXPECT_LT(env.state().x, 4.7);  // still in the pool
}

TEST(AuvDynamics, YawRateTracksTheClippedCommand) {
    const double dt = 1.0 / 30.0;
    for (float a : {0.5f, -0.75f, 1.0f, 5.0f, -5.0f}) {
        SCOPED_TRACE(a);
        AuvPool env(params_with_obstacles(0));
        env.set_layout({}, 4.5, 4.5);
        AuvState s;
        s.speed = 0.9;
        env.set_state(s);
        std::vector<float> obs(env.obs_dim());
        float bar, lyap;
        double max_yaw_accel = 0;
        for (int k = 0; k < 150; ++k) {
            const AuvState p = env.state();
            env.step(&a, obs.data(), &bar, &lyap);
            const AuvState &n = env.state();
            max_yaw_accel = std::max(max_yaw_accel, std::abs(n.yaw_rate - p.yaw_rate) / dt);
            // Semi-implicit Euler: the pose moves with the new rates.
            EXPECT_NEAR(std::abs(wrap(n.yaw - (p.yaw + n.yaw_rate * dt))), 0.0, 1e-12);
            EXPECT_NEAR(n.x, p.x + n.speed * std::cos(n.yaw) * dt, 1e-12);
            EXPECT_NEAR(n.y, p.y + n.speed * std::sin(n.yaw) * dt, 1e-12);
            EXPECT_GT(n.yaw, -kPi);
            EXPECT_LE(n.yaw, kPi);
        }
        const double target = std::max(-1.0, std::min(1.0, double(a)));  // max_yaw_rate 1
        EXPECT_NEAR(env.state().yaw_rate, target, 1e-3);
        EXPECT_NEAR(obs[9], target, 1e-3);
        EXPECT_LE(max_yaw_accel, 2.0 + 1e-9);
        EXPECT_GE(max_yaw_accel, 2.0 - 1e-9);  // every command here saturates at first
    }
}

TEST(AuvDynamics, ActionIsClipped) {
    for (float big : {5.0f, -5.0f, 1e30f}) {
        AuvPool a(params_with_obstacles(0)), b(params_with_obstacles(0));
        a.set_layout({}, 4.5, 4.5);
        b.set_layout({}, 4.5, 4.5);
        const float one = big > 0 ? 1.0f : -1.0f;
        std::vector<float> oa(a.obs_dim()), ob(b.obs_dim());
        float ha, hb, la, lb;
        for (int k = 0; k < 60; ++k) {
            a.step(&big, oa.data(), &ha, &la);
            b.step(&one, ob.data(), &hb, &lb);
        }
        EXPECT_EQ(a.state().yaw_rate, b.state().yaw_rate);
        EXPECT_EQ(a.state().yaw, b.state().yaw);
        EXPECT_EQ(a.state().x, b.state().x);
        EXPECT_EQ(a.state().y, b.state().y);
        EXPECT_EQ(0, std::memcmp(oa.data(), ob.data(), oa.size() * sizeof(float)));
    }
}

TEST(AuvDynamics, OneStepByHand) {
    AuvPool env(params_with_obstacles(0));
    env.set_layout({}, 4.5, 4.5);
    std::vector<float> obs(env.obs_dim());
    float bar, lyap;
    const double dt = 1.0 / 30.0;
    {
        // Unsaturated: speed error 0.4 (previous 0.375), yaw-rate error 0.3 (previous 0.125).
        AuvState s{0.3, -0.7, 0.4, 0.5, 0.2, 0.375, 0.125};
        env.set_state(s);
        const float a = 0.5f;
        env.step(&a, obs.data(), &bar, &lyap);
        const double accel = 2.0 * 0.4 + 0.05 * (0.4 - 0.375) / dt;      // 0.8375
        const double yaw_accel = 5.0 * 0.3 + 0.05 * (0.3 - 0.125) / dt;  // 1.7625
        const double v = 0.5 + accel * dt, r = 0.2 + yaw_accel * dt, yaw = 0.4 + r * dt;
        const AuvState &n = env.state();
        EXPECT_NEAR(accel, 0.8375, 1e-12);
        EXPECT_NEAR(yaw_accel, 1.7625, 1e-12);
        EXPECT_NEAR(n.speed, v, 1e-12);
        EXPECT_NEAR(n.yaw_rate, r, 1e-12);
        EXPECT_NEAR(n.yaw, yaw, 1e-12);
        EXPECT_NEAR(n.x, 0.3 + v * std::cos(yaw) * dt, 1e-12);
        EXPECT_NEAR(n.y, -0.7 + v * std::sin(yaw) * dt, 1e-12);
        EXPECT_NEAR(n.speed_error, 0.4, 1e-12);
        EXPECT_NEAR(n.yaw_rate_error, 0.3, 1e-12);
        // Numbers: v = 0.5279166..., r = 0.25875, yaw = 0.408625.
        EXPECT_NEAR(n.speed, 0.52791666666666667, 1e-12);
        EXPECT_NEAR(n.yaw, 0.408625, 1e-12);
    }
    {
        // Saturated both ways: speed 1.2 over the reference, yaw rate 0.6 against -1.
        AuvState s{-1, 2, 3.1, 1.2, 0.6, 0.2, 0.0};
        env.set_state(s);
        const float a = -1.0f;
        env.step(&a, obs.data(), &bar, &lyap);
        // accel = 2 (-0.3) + 0.05 (-0.5) 30 = -1.35 -> -1; yaw accel = -8 + 0.05 (-1.6) 30
        // -> -2.
        const double v = 1.2 - dt, r = 0.6 - 2 * dt, yaw = wrap(3.1 + r * dt);
        const AuvState &n = env.state();
        EXPECT_NEAR(n.speed, v, 1e-12);
        EXPECT_NEAR(n.yaw_rate, r, 1e-12);
        EXPECT_NEAR(n.yaw, yaw, 1e-12);
        EXPECT_NEAR(n.x, -1 + v * std::cos(yaw) * dt, 1e-12);
        EXPECT_NEAR(n.y, 2 + v * std::sin(yaw) * dt, 1e-12);
    }
    {
        // The yaw wraps: 0.01 rad short of pi, turning at 0.92 rad/s, it crosses to -pi.
        AuvState s{0, 0, kPi - 0.01, 0.0, 0.9, 0.9, 0.0};
        env.set_state(s);
        const float a = 1.0f;
        env.step(&a, obs.data(), &bar, &lyap);
        const AuvState &n = env.state();
        EXPECT_LT(n.yaw, 0.0);
        EXPECT_NEAR(n.yaw, kPi - 0.01 + n.yaw_rate * dt - 2 * kPi, 1e-12);
        EXPECT_NEAR(obs[14], n.yaw / kPi, 1e-6);
    }
}

}  // namespace
}  // namespace sim
}  // namespace cac
