// The auv_pool layouts and options: resets are deterministic and keep the layout contract,
// options are checked and named.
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
// 5. Reset.

bool same_box(const Box2 &a, const Box2 &b) {
    return a.x == b.x && a.y == b.y && a.length == b.length && a.width == b.width && a.yaw == b.yaw;
}

TEST(AuvReset, Deterministic) {
    AuvPool a(AuvPoolParams{}), b(AuvPoolParams{});
    std::vector<float> oa(17), ob(17), oc(17);
    float ha, hb, la, lb;
    a.reset(123, oa.data(), &ha, &la);
    b.reset(99, ob.data(), &hb, &lb);  // a different history first
    b.reset(123, ob.data(), &hb, &lb);
    EXPECT_EQ(0, std::memcmp(oa.data(), ob.data(), 17 * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(&ha, &hb, sizeof ha));
    EXPECT_EQ(0, std::memcmp(&la, &lb, sizeof la));
    for (size_t i = 0; i < 9; ++i)
        EXPECT_TRUE(same_box(a.world().obstacles()[i], b.world().obstacles()[i])) << i;
    EXPECT_EQ(a.goal_x(), b.goal_x());
    EXPECT_EQ(a.state().yaw, b.state().yaw);
    EXPECT_EQ(a.describe(), b.describe());
    // Different seeds, different layouts.
    size_t differ = 0;
    for (uint64_t seed = 0; seed < 50; ++seed) {
        a.reset(seed, oa.data(), &ha, &la);
        b.reset(seed + 1, ob.data(), &hb, &lb);
        differ += std::memcmp(oa.data(), ob.data(), 17 * sizeof(float)) != 0 &&
                  !same_box(a.world().obstacles()[0], b.world().obstacles()[0]);
    }
    EXPECT_EQ(differ, 50u);
    // observe() after reset repeats reset's output.
    a.observe(oc.data(), &hb, &lb);
    EXPECT_EQ(0, std::memcmp(oa.data(), oc.data(), 17 * sizeof(float)));
    EXPECT_EQ(ha, hb);
}

TEST(AuvReset, LayoutContractOverSeeds) {
    AuvPool env(AuvPoolParams{});
    const double h = 5;
    std::vector<float> obs(17);
    float bar, lyap;
    int corner_count[4] = {0, 0, 0, 0};
    double max_heading_dev = 0, min_start_clear = kInf, min_goal_clear = kInf;
    for (uint64_t seed = 1000; seed < 1600; ++seed) {
        SCOPED_TRACE(seed);
        env.reset(seed, obs.data(), &bar, &lyap);
        const AuvState &s = env.state();
        // At rest at a corner 1 m from both walls.
        ASSERT_EQ(std::abs(s.x), 4.0);
        ASSERT_EQ(std::abs(s.y), 4.0);
        EXPECT_EQ(s.speed, 0.0);
        EXPECT_EQ(s.yaw_rate, 0.0);
        const double sx = s.x > 0 ? 1 : -1, sy = s.y > 0 ? 1 : -1;
        corner_count[(sx > 0) + 2 * (sy > 0)]++;
        // Heading toward the centre +- 30 degrees.
        const double dev = std::abs(wrap(s.yaw - std::atan2(-s.y, -s.x)));
        EXPECT_LE(dev, 30 * kDeg + 1e-12);
        max_heading_dev = std::max(max_heading_dev, dev);
        // Goal in the other diagonal half, 0.5 m from the walls.
        const double gx = env.goal_x(), gy = env.goal_y();
        EXPECT_LT(sx * gx + sy * gy, 0.0);
        EXPECT_LE(std::abs(gx), 4.5);
        EXPECT_LE(std::abs(gy), 4.5);
        EXPECT_NEAR(obs[15], gx / 5, 1e-6);
        EXPECT_NEAR(obs[16], gy / 5, 1e-6);
        // Obstacles: 9 unit cubes, centres 0.5 m inside the walls, clear of start and goal.
        const std::vector<Box2> &obstacles = env.world().obstacles();
        ASSERT_EQ(obstacles.size(), 9u);
        const Poly hull = corners(s.x, s.y, 0.6, 0.5, s.yaw);
        for (const Box2 &b : obstacles) {
            EXPECT_EQ(b.length, 1.0);
            EXPECT_EQ(b.width, 1.0);
            EXPECT_LE(std::abs(b.x), 4.5);
            EXPECT_LE(std::abs(b.y), 4.5);
            const Poly p = corners(b);
            const double ds = point_polygon(p, {s.x, s.y}), dg = point_polygon(p, {gx, gy});
            EXPECT_GE(ds, 1.5 - 1e-6);
            EXPECT_GE(dg, 1.0 - 1e-6);
            min_start_clear = std::min(min_start_clear, ds);
            min_goal_clear = std::min(min_goal_clear, dg);
            EXPECT_FALSE(overlap(hull, p));
        }
        EXPECT_LT(wall_excess(hull, h), 0.0);
        EXPECT_FALSE(env.world().hull_collides());
    }
    std::printf(
        "[   info   ] reset: corners %d %d %d %d, max heading deviation %.2f deg, "
        "min start clearance %.4f, min goal clearance %.4f\n",
        corner_count[0], corner_count[1], corner_count[2], corner_count[3], max_heading_dev / kDeg,
        min_start_clear, min_goal_clear);
    for (int c : corner_count) EXPECT_GT(c, 100);  // 600 draws, 150 expected per corner
    EXPECT_GT(max_heading_dev, 28 * kDeg);         // the spread is used
    // The sampling is tight against its bounds, not far inside them.
    EXPECT_LT(min_start_clear, 1.6);
    EXPECT_LT(min_goal_clear, 1.1);
}

TEST(AuvReset, StartCornerFixesTheCorner) {
    // 0 (-,-), 1 (+,-), 2 (+,+), 3 (-,+), counter-clockwise from the bottom left.
    const double signs[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (int c = 0; c < 4; ++c) {
        AuvPoolParams p;
        p.start_corner = c;
        AuvPool env(p);
        std::vector<float> obs(17);
        float bar, lyap;
        for (uint64_t seed = 0; seed < 40; ++seed) {
            env.reset(seed, obs.data(), &bar, &lyap);
            EXPECT_EQ(env.state().x, 4 * signs[c][0]) << c << " " << seed;
            EXPECT_EQ(env.state().y, 4 * signs[c][1]) << c << " " << seed;
            EXPECT_LT(signs[c][0] * env.goal_x() + signs[c][1] * env.goal_y(), 0.0);
        }
    }
    // Through the option text as well.
    auto ep = make_builtin("auv_pool", "start_corner=2", 5);
    auto *env = dynamic_cast<AuvPool *>(&ep->env());
    ASSERT_NE(env, nullptr);
    std::vector<float> obs(17);
    for (int k = 0; k < 10; ++k) {
        ep->reset(obs.data());
        EXPECT_EQ(env->state().x, 4.0);
        EXPECT_EQ(env->state().y, 4.0);
        EXPECT_NEAR(obs[12], 0.8f, 1e-7);
        EXPECT_NEAR(obs[13], 0.8f, 1e-7);
    }
}

// ---------------------------------------------------------------------------------------
// 7. Options.

TEST(AuvOptions, DimensionsAndBeams) {
    auto ep = make_builtin("auv_pool", nullptr, 1);
    EXPECT_EQ(ep->obs_dim(), 17u);
    EXPECT_EQ(ep->act_dim(), 1u);
    EXPECT_EQ(ep->n_barriers(), 1u);
    EXPECT_EQ(ep->env().max_episode_steps(), 2000u);
    std::vector<float> obs(17);
    ep->reset(obs.data());
    for (int k = 0; k < 9; ++k) {
        EXPECT_GE(obs[k], 0.0f);
        EXPECT_LE(obs[k], 1.0f);
    }

    auto ep5 = make_builtin("auv_pool", "beams=5", 1);
    EXPECT_EQ(ep5->obs_dim(), 13u);
    auto *env5 = dynamic_cast<AuvPool *>(&ep5->env());
    ASSERT_NE(env5, nullptr);
    for (size_t k = 0; k < 5; ++k)
        EXPECT_NEAR(env5->beam_angle(k), (-60.0 + 30.0 * double(k)) * kDeg, 1e-12) << k;
    std::vector<float> obs5(13);
    ep5->reset(obs5.data());
    const AuvState &s = env5->state();
    EXPECT_NEAR(obs5[8], s.x / 5, 1e-7);  // the tail shifts with the beam count
    EXPECT_NEAR(obs5[9], s.y / 5, 1e-7);
    EXPECT_NEAR(obs5[10], s.yaw / kPi, 1e-7);
    EXPECT_NEAR(obs5[11], env5->goal_x() / 5, 1e-7);
    EXPECT_NEAR(obs5[12], env5->goal_y() / 5, 1e-7);
    for (size_t k = 0; k < 5; ++k)
        EXPECT_NEAR(
            obs5[k],
            ref_range(env5->world().obstacles(), 5, {s.x, s.y}, s.yaw + env5->beam_angle(k), 10) /
                10,
            1e-6)
            << k;
}

TEST(AuvOptions, BadOptionsNameTheKey) {
    const char *cases[][2] = {
        {"beems=5", "beems"},
        {"beams=0", "beams"},
        {"beams=361", "beams"},
        {"beams=2.5", "beams"},
        {"beams=five", "beams"},
        {"obstacles=-1", "obstacles"},
        {"pool_half_size=0", "pool_half_size"},
        {"pool_half_size=-3", "pool_half_size"},
        {"dt=0", "dt"},
        {"max_range=inf", "max_range"},
        {"max_range=nan", "max_range"},
        {"start_corner=4", "start_corner"},
        {"start_corner=-2", "start_corner"},
        {"start_offset=5", "start_offset"},
        {"start_offset=6", "start_offset"},
        {"goal_wall_margin=5", "goal_wall_margin"},
        {"heading_spread_deg=181", "heading_spread_deg"},
        {"beam_spread_deg=-1", "beam_spread_deg"},
        {"hull_length=0", "hull_length"},
        {"max_steps=0", "max_steps"},
        {"beams=5;beams=7", "beams"},
    };
    for (const auto &c : cases) {
        SCOPED_TRACE(c[0]);
        try {
            make_builtin("auv_pool", c[0], 1);
            ADD_FAILURE() << "no error";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
            EXPECT_NE(std::string(e.what()).find(c[1]), std::string::npos) << e.what();
        }
    }
    EXPECT_NO_THROW(make_builtin("auv_pool", "beams=1;start_corner=3;obstacles=0", 1));
}

TEST(AuvOptions, ImpossibleLayoutFailsAtReset) {
    // A 30 m obstacle covers the whole pool wherever it is: every draw is rejected.
    auto ep = make_builtin("auv_pool", "obstacle_size=30;max_layout_draws=50", 1);
    std::vector<float> obs(17);
    try {
        ep->reset(obs.data());
        ADD_FAILURE() << "no error";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
        EXPECT_NE(std::string(e.what()).find("obstacle 0"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace sim
}  // namespace cac
