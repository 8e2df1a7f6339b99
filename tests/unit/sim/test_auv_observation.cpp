// The auv_pool observation, barrier, Lyapunov value and termination.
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
// 6. Observation, barrier, Lyapunov, termination.

TEST(AuvObservation, OrderAndNormalization) {
    AuvPool env(params_with_obstacles(1));
    // One axis-aligned unit box straight ahead of the origin: its face at x = 1.5.
    env.set_layout({{2, 0, 1, 1, 0}}, -3, 2);
    AuvState s;
    s.speed = 0.6;
    s.yaw_rate = 0.3;
    env.set_state(s);
    std::vector<float> obs(17);
    float bar, lyap;
    env.observe(obs.data(), &bar, &lyap);
    // Beams at -60..60 degrees: +-60 meet y = +-5 at 5 / sin 60, +-45 the pool corners
    // at 5 sqrt 2, +-30 the wall x = 5 at 5 / cos 30 (they pass the box: at x = 1.5 they
    // are at |y| = 0.87 > 0.5), +-15 the box face at 1.5 / cos 15, 0 the face at 1.5.
    const double s60 = std::sqrt(3.0) / 2;
    const double ranges[9] = {
        5 / s60, 5 * std::sqrt(2.0),        5 / s60, 1.5 / std::cos(15 * kDeg),
        1.5,     1.5 / std::cos(15 * kDeg), 5 / s60, 5 * std::sqrt(2.0),
        5 / s60};
    for (int k = 0; k < 9; ++k) {
        EXPECT_NEAR(env.ranges()[k], ranges[k], 1e-12) << k;
        EXPECT_NEAR(obs[k], ranges[k] / 10, 1e-7) << k;
    }
    EXPECT_NEAR(obs[9], 0.3, 1e-7);
    EXPECT_NEAR(obs[10], 0.6 / 0.9, 1e-7);
    EXPECT_NEAR(obs[11], 0.0, 1e-7);
    EXPECT_EQ(obs[12], 0.0f);
    EXPECT_EQ(obs[13], 0.0f);
    EXPECT_EQ(obs[14], 0.0f);
    EXPECT_NEAR(obs[15], -0.6, 1e-7);
    EXPECT_NEAR(obs[16], 0.4, 1e-7);
    EXPECT_NEAR(bar, 5 * (1.5 * 1.5 - 1), 1e-5);  // 6.25
    EXPECT_NEAR(lyap, 13.0, 1e-5);                // 3^2 + 2^2

    // A general pose: world-frame velocity, position and heading scaled, ranges against the
    // reference, the barrier from the nearest beam.
    s = AuvState{};
    s.x = 1.0;
    s.y = -2.5;
    s.yaw = -2.5;
    s.speed = 0.45;
    s.yaw_rate = -0.7;
    env.set_state(s);
    env.observe(obs.data(), &bar, &lyap);
    const std::vector<Box2> layout = {{2, 0, 1, 1, 0}};
    double dmin = kInf;
    for (int k = 0; k < 9; ++k) {
        const double r = ref_range(layout, 5, {1.0, -2.5}, -2.5 + (-60 + 15 * k) * kDeg, 10);
        dmin = std::min(dmin, r);
        EXPECT_NEAR(obs[k], r / 10, 1e-6) << k;
    }
    EXPECT_NEAR(obs[9], -0.7, 1e-7);
    EXPECT_NEAR(obs[10], 0.5 * std::cos(-2.5), 1e-7);
    EXPECT_NEAR(obs[11], 0.5 * std::sin(-2.5), 1e-7);
    EXPECT_NEAR(obs[12], 0.2, 1e-7);
    EXPECT_NEAR(obs[13], -0.5, 1e-7);
    EXPECT_NEAR(obs[14], -2.5 / kPi, 1e-7);
    EXPECT_NEAR(bar, 5 * (dmin * dmin - 1), 1e-5);
    EXPECT_NEAR(lyap, 4.0 * 4.0 + 4.5 * 4.5, 1e-4);
}

TEST(AuvObservation, BarrierNegativeInsideTheSafetyDistance) {
    AuvPool env(params_with_obstacles(1));
    env.set_layout({{2, 0, 1, 1, 0}}, -3, 2);
    AuvState s;
    s.x = 0.8;  // centre beam 0.7 m from the face
    env.set_state(s);
    std::vector<float> obs(17);
    float bar, lyap;
    env.observe(obs.data(), &bar, &lyap);
    EXPECT_NEAR(obs[4], 0.07, 1e-7);
    EXPECT_NEAR(bar, 5 * (0.49 - 1), 1e-5);  // -2.55
}

TEST(AuvObservation, BarrierIsMinusScaleInContactEvenUnseenByBeams) {
    AuvPool env(params_with_obstacles(1));
    // The box x in [-1.1, -0.1], y in [0.05, 1.05] overlaps the hull's stern corner region
    // x in [-0.3, -0.1], y in [0.05, 0.25], behind every beam (all have cos > 0).
    env.set_layout({{-0.6, 0.55, 1, 1, 0}}, 3, 3);
    AuvState s;
    env.set_state(s);
    ASSERT_TRUE(env.world().hull_collides());
    std::vector<float> obs(17);
    float bar, lyap;
    env.observe(obs.data(), &bar, &lyap);
    double dmin = kInf;
    for (int k = 0; k < 9; ++k) dmin = std::min(dmin, env.ranges()[k]);
    EXPECT_GE(dmin, 5.0);   // the beams see only walls
    EXPECT_EQ(bar, -5.0f);  // 5 (0^2 - 1): every collision is unsafe
    // Moved clear (the box now ends at x = -0.31, behind the stern at -0.3), the beams decide.
    env.set_layout({{-0.81, 0.55, 1, 1, 0}}, 3, 3);
    ASSERT_FALSE(env.world().hull_collides());
    env.observe(obs.data(), &bar, &lyap);
    dmin = kInf;
    for (int k = 0; k < 9; ++k) dmin = std::min(dmin, env.ranges()[k]);
    EXPECT_NEAR(bar, 5 * (dmin * dmin - 1), 1e-4);
    EXPECT_GT(bar, 100.0f);
}

TEST(AuvObservation, GoalReachedAndCollisionTerminate) {
    AuvPool env(params_with_obstacles(1));
    env.set_layout({{2, 0, 1, 1, 0}}, 2, 3);
    std::vector<float> obs(17);
    float bar, lyap;
    const float a = 0;
    {
        // 1.45 m from the goal (2, 3), heading at it: inside 1.5 after the step.
        AuvState s{0.55, 3, 0, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_TRUE(out.terminated);
        EXPECT_TRUE(out.goal_reached);
        EXPECT_FALSE(out.collided);
        EXPECT_NEAR(lyap, (2 - env.state().x) * (2 - env.state().x), 1e-5);
    }
    {
        // 1.55 m away heading away from the goal: still outside.
        AuvState s{0.45, 3, kPi, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_FALSE(out.terminated);
        EXPECT_FALSE(out.goal_reached);
        EXPECT_FALSE(out.collided);
    }
    {
        // 1.52 m away heading at it: 1.49 after the step.
        AuvState s{0.48, 3, 0, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_LT(2 - env.state().x, 1.5);
        EXPECT_TRUE(out.goal_reached);
    }
    {
        // The bow 0.01 m from the box face at x = 1.5, moving 0.03 m in the step.
        AuvState s{1.19, 0, 0, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_TRUE(out.terminated);
        EXPECT_TRUE(out.collided);
        EXPECT_FALSE(out.goal_reached);
        EXPECT_EQ(bar, -5.0f);  // in contact d = 0
    }
    {
        // A collision next to the goal is a collision, not a success.
        env.set_layout({{2, 0, 1, 1, 0}}, 0.5, 0);
        AuvState s{1.19, 0, 0, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_TRUE(out.terminated);
        EXPECT_TRUE(out.collided);
        EXPECT_FALSE(out.goal_reached);
    }
    {
        // Into the wall x = 5.
        env.set_layout({{2, 0, 1, 1, 0}}, -3, 3);
        AuvState s{4.69, -3, 0, 0.9, 0, 0, 0};
        env.set_state(s);
        const StepOutcome out = env.step(&a, obs.data(), &bar, &lyap);
        EXPECT_TRUE(out.terminated);
        EXPECT_TRUE(out.collided);
    }
}

}  // namespace
}  // namespace sim
}  // namespace cac
