// The auv_pool contact and clearance (sim/auv_world.h, FCL) against the planar reference of
// auv_geometry_reference.h: contact against edge crossing plus vertex containment,
// clearances against point/segment distances.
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
// 2. and 3. Contact and clearance.

// Random obstacles anywhere in the pool (they may overlap each other and poke through the
// walls) and hull poses near an obstacle or near a wall.
struct Sample {
    double x, y, yaw;
};

Sample near_something(Rng &rng, const std::vector<Box2> &obstacles, double h) {
    Sample s;
    s.yaw = rng.uniform(-kPi, kPi);
    if (rng.uniform() < 0.15) {
        // Near a wall: one coordinate within 0.6 m of +-h.
        const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
        const double along = rng.uniform(-h, h), off = side * (h - rng.uniform(-0.1, 0.6));
        if (rng.uniform() < 0.5) {
            s.x = off;
            s.y = along;
        } else {
            s.x = along;
            s.y = off;
        }
        return s;
    }
    const Box2 &b = obstacles[rng.below(obstacles.size())];
    // Obstacle half diagonal 0.71 plus hull half diagonal 0.39, and some room beyond.
    const double r = 1.3 * std::sqrt(rng.uniform()), a = rng.uniform(-kPi, kPi);
    s.x = b.x + r * std::cos(a);
    s.y = b.y + r * std::sin(a);
    return s;
}

std::vector<Box2> random_obstacles(Rng &rng, size_t n, double h) {
    std::vector<Box2> v(n);
    for (Box2 &b : v) {
        b.x = rng.uniform(-h + 0.5, h - 0.5);
        b.y = rng.uniform(-h + 0.5, h - 0.5);
        b.length = rng.uniform(0.3, 1.5);
        b.width = rng.uniform(0.3, 1.5);
        b.yaw = rng.uniform(-kPi, kPi);
    }
    return v;
}

TEST(AuvContact, HullCollidesMatchesPolygonOverlap) {
    const double h = 5, hl = 0.6, hw = 0.5;
    AuvWorld world(h, 1.0, 9, hl, hw);
    Rng rng(77);
    size_t decided = 0, skipped = 0, hits = 0, frees = 0, wall_hits = 0, bad = 0;
    for (int layout = 0; layout < 200; ++layout) {
        const std::vector<Box2> obstacles = random_obstacles(rng, 9, h);
        world.set_obstacles(obstacles);
        for (int pose = 0; pose < 100; ++pose) {
            const Sample s = near_something(rng, obstacles, h);
            const Poly hull = corners(s.x, s.y, hl, hw, s.yaw);
            // The reference decision and how far the pose is from touching.
            bool ref = false;
            double margin = kInf;
            for (const Box2 &b : obstacles) {
                const Poly p = corners(b);
                const bool o = overlap(hull, p);
                ref |= o;
                margin = std::min(margin, o ? penetration(hull, p) : polygon_distance(hull, p));
            }
            const double excess = wall_excess(hull, h);
            const bool wall = excess >= 0;
            ref |= wall;
            margin = std::min(margin, std::abs(excess));
            if (margin < 1e-6) {
                ++skipped;
                continue;
            }
            world.set_hull(s.x, s.y, s.yaw);
            const bool got = world.hull_collides();
            ++decided;
            hits += ref;
            frees += !ref;
            wall_hits += wall;
            if (got != ref && ++bad <= 10)
                ADD_FAILURE() << "layout " << layout << " hull (" << s.x << ", " << s.y << ", "
                              << s.yaw << "): FCL " << got << ", reference " << ref << ", margin "
                              << margin;
        }
    }
    std::printf(
        "[   info   ] contact: %zu decided (%zu colliding, %zu of them walls, %zu free), "
        "%zu skipped\n",
        decided, hits, wall_hits, frees, skipped);
    EXPECT_EQ(bad, 0u);
    EXPECT_GE(decided, 19900u);
    EXPECT_GT(hits, 5000u);
    EXPECT_GT(frees, 5000u);
    EXPECT_GT(wall_hits, 500u);
}

TEST(AuvContact, WallsCollide) {
    AuvWorld world(5, 1.0, 0, 0.6, 0.5);
    world.set_obstacles({});
    // Heading +x, the bow is at x + 0.3: past x = 5 it is in the wall.
    world.set_hull(4.69, 0, 0);
    EXPECT_FALSE(world.hull_collides());
    world.set_hull(4.71, 0, 0);
    EXPECT_TRUE(world.hull_collides());
    // Every wall, heading into it.
    world.set_hull(-4.71, 1, kPi);
    EXPECT_TRUE(world.hull_collides());
    world.set_hull(2, 4.71, kPi / 2);
    EXPECT_TRUE(world.hull_collides());
    world.set_hull(-3, -4.71, -kPi / 2);
    EXPECT_TRUE(world.hull_collides());
    // Broadside (width 0.5) the same position is free.
    world.set_hull(4.71, 0, kPi / 2);
    EXPECT_FALSE(world.hull_collides());
    // A corner of a 45-degree hull: half diagonal projected on x is (0.6 + 0.5) / 2 / sqrt 2.
    const double reach = 0.55 * std::sqrt(0.5);
    world.set_hull(5 - reach - 1e-3, -2, kPi / 4);
    EXPECT_FALSE(world.hull_collides());
    world.set_hull(5 - reach + 1e-3, -2, kPi / 4);
    EXPECT_TRUE(world.hull_collides());
    // Near a pool corner, poking past y = -5 only.
    world.set_hull(-4.5, -4.71, -kPi / 2);
    EXPECT_TRUE(world.hull_collides());
    world.set_hull(-4.5, -4.5, 0);
    EXPECT_FALSE(world.hull_collides());
}

// The contact decision and the clearance near touching: a hull approaches an obstacle face
// to a gap (or overlap) delta, face to face and corner first, with both boxes rotated.
TEST(AuvContact, SharpNearTouching) {
    AuvWorld world(5, 1.0, 1, 0.6, 0.5);
    const double oyaw = 0.3;
    world.set_obstacles({{2, 0.5, 1, 1, oyaw}});
    const Poly obstacle = corners(2, 0.5, 1, 1, oyaw);
    const V2 n{-std::cos(oyaw), -std::sin(oyaw)};  // the obstacle's -x face's normal
    // Hull centre distance from the obstacle centre at contact: face to face 0.5 + 0.3; with
    // the hull turned 45 degrees its corner leads, 0.5 + (0.3 + 0.25) sqrt(1/2).
    struct Approach {
        double yaw, contact;
    };
    const Approach approaches[] = {{oyaw, 0.8}, {oyaw + kPi / 4, 0.5 + 0.55 * std::sqrt(0.5)}};
    double max_clear_err = 0;
    for (const Approach &a : approaches) {
        for (double delta : {1e-3, 1e-5, 1e-7, 1e-9, -1e-9, -1e-7, -1e-5, -1e-3}) {
            const double r = a.contact + delta;
            const double x = 2 + r * n.x, y = 0.5 + r * n.y;
            const Poly hull = corners(x, y, 0.6, 0.5, a.yaw);
            ASSERT_EQ(overlap(hull, obstacle), delta < 0) << delta;
            world.set_hull(x, y, a.yaw);
            EXPECT_EQ(world.hull_collides(), delta < 0) << "yaw " << a.yaw << " gap " << delta;
            const double clear = world.hull_clearance();
            if (delta > 0) {
                const double ref = polygon_distance(hull, obstacle);
                EXPECT_NEAR(ref, delta, 1e-12);
                max_clear_err = std::max(max_clear_err, std::abs(clear - ref));
                EXPECT_NEAR(clear, ref, 1e-9) << "yaw " << a.yaw << " gap " << delta;
            } else {
                EXPECT_EQ(clear, 0.0) << "yaw " << a.yaw << " overlap " << -delta;
            }
        }
    }
    std::printf("[   info   ] near touching: max clearance error %.3g m\n", max_clear_err);
}

TEST(AuvClearance, HullAndPointClearanceMatchPolygonDistances) {
    const double h = 5, hl = 0.6, hw = 0.5;
    AuvWorld world(h, 1.0, 9, hl, hw);
    Rng rng(4242);
    double max_hull_err = 0, max_point_err = 0, max_contact_clearance = 0;
    size_t hull_checks = 0, hull_outliers = 0, point_checks = 0, contacts = 0;
    for (int layout = 0; layout < 200; ++layout) {
        const std::vector<Box2> obstacles = random_obstacles(rng, 9, h);
        world.set_obstacles(obstacles);
        for (int pose = 0; pose < 100; ++pose) {
            const Sample s = near_something(rng, obstacles, h);
            const Poly hull = corners(s.x, s.y, hl, hw, s.yaw);
            bool touching = wall_excess(hull, h) >= 0;
            double ref = -wall_excess(hull, h);  // the nearest wall point faces a vertex
            for (const Box2 &b : obstacles) {
                const Poly p = corners(b);
                if (overlap(hull, p))
                    touching = true;
                else
                    ref = std::min(ref, polygon_distance(hull, p));
            }
            world.set_hull(s.x, s.y, s.yaw);
            const double got = world.hull_clearance();
            if (touching) {
                ++contacts;
                max_contact_clearance = std::max(max_contact_clearance, got);
                continue;
            }
            ++hull_checks;
            const double err = std::abs(got - ref);
            max_hull_err = std::max(max_hull_err, err);
            // FCL's GJK box-box distance overestimated by up to 0.1 m about once in 1e4 poses
            // (see HullClearanceCoplanarGjkCase); the exact planar distance must not.
            if (err > 1e-9) {
                ++hull_outliers;
                std::printf(
                    "[   info   ] hull clearance outlier at (%.17g, %.17g, %.17g): FCL %.9g, "
                    "reference %.9g\n",
                    s.x, s.y, s.yaw, got, ref);
            }
        }
        for (int q = 0; q < 50; ++q) {
            const size_t i = rng.below(obstacles.size());
            const Box2 &b = obstacles[i];
            const double x = b.x + rng.uniform(-2, 2), y = b.y + rng.uniform(-2, 2);
            const double ref = point_polygon(corners(b), {x, y});
            const double got = world.point_clearance(i, x, y);
            ++point_checks;
            max_point_err = std::max(max_point_err, std::abs(got - ref));
            EXPECT_NEAR(got, ref, 1e-9) << "obstacle " << i << " point (" << x << ", " << y << ")";
        }
    }
    std::printf(
        "[   info   ] clearance: hull %zu checks, max error %.3g m, %zu over 1e-9; point %zu "
        "checks, max error %.3g m; %zu in contact, max clearance reported there %.3g\n",
        hull_checks, max_hull_err, hull_outliers, point_checks, max_point_err, contacts,
        max_contact_clearance);
    EXPECT_GT(hull_checks, 5000u);
    EXPECT_GT(contacts, 5000u);
    EXPECT_EQ(hull_outliers, 0u);
    // In contact the clearance is 0 (FCL's negative or -1 distance is clamped).
    EXPECT_EQ(max_contact_clearance, 0.0);
}

// The pose where FCL's distance (libccd's GJK on two boxes of the same height, coplanar top
// and bottom faces) returned 0.4017 m for a true 0.3046 m; hull_clearance() now measures
// the planar distance exactly.
TEST(AuvClearance, HullClearanceCoplanarGjkCase) {
    const Box2 b{2.9788822324182362, -3.270731937346997, 0.60114035572543367, 0.84289965538385558,
                 2.1936105116219822};
    const double x = 3.3210201988589079, y = -2.2531750440995841, yaw = -0.25194810904388532;
    AuvWorld world(5, 1.0, 1, 0.6, 0.5);
    world.set_obstacles({b});
    world.set_hull(x, y, yaw);
    const Poly hull = corners(x, y, 0.6, 0.5, yaw);
    const double ref = polygon_distance(hull, corners(b));
    EXPECT_NEAR(ref, 0.304586914, 1e-9);
    EXPECT_LT(ref, -wall_excess(hull, 5));  // the obstacle, not a wall, is nearest
    EXPECT_NEAR(world.hull_clearance(), ref, 1e-9);
}

}  // namespace
}  // namespace sim
}  // namespace cac
