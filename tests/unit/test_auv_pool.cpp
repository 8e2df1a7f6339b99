// The auv_pool environment and its FCL geometry (sim/auv_world.h) against the planar
// reference of auv_geometry_reference.h, written from scratch: the range finder against
// ray/segment intersection with every rectangle edge (the library uses the slab method),
// contact against edge crossing plus vertex containment, clearances against point/segment
// distances. No expected value comes from the library (the beam angles it reports are fed
// to the reference, and checked against the documented psi + (-60 + 15k) degrees on their
// own).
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

AuvPoolParams params_with_obstacles(uint32_t n) {
    AuvPoolParams p;
    p.obstacles = n;
    return p;
}

// ---------------------------------------------------------------------------------------
// 1. Range finder.

TEST(AuvRangeFinder, BeamAnglesAreTheSpecs) {
    AuvPool env(AuvPoolParams{});
    for (size_t k = 0; k < 9; ++k)
        EXPECT_NEAR(env.beam_angle(k), (-60.0 + 15.0 * double(k)) * kDeg, 1e-12) << k;
    EXPECT_EQ(env.beam_angle(4), 0.0);  // the centre beam looks exactly ahead
}

TEST(AuvRangeFinder, MatchesSegmentReferenceOnRandomLayouts) {
    AuvPool env(AuvPoolParams{});
    const double h = env.params().half_size, max_range = env.params().max_range;
    ASSERT_EQ(max_range, 10.0);
    std::vector<float> obs(env.obs_dim());
    float bar, lyap;
    Rng rng(20240611);
    double max_err = 0;
    size_t beams = 0, bad = 0, capped = 0, inside_scans = 0, obstacle_hits = 0;
    for (uint64_t seed = 0; seed < 500; ++seed) {
        env.reset(seed, obs.data(), &bar, &lyap);
        const std::vector<Box2> obstacles = env.world().obstacles();
        ASSERT_EQ(obstacles.size(), 9u);
        for (int pose = 0; pose < 20; ++pose) {
            AuvState s;
            s.x = rng.uniform(-h + 1e-3, h - 1e-3);
            s.y = rng.uniform(-h + 1e-3, h - 1e-3);
            s.yaw = rng.uniform(-kPi, kPi);
            env.set_state(s);
            bool in_obstacle = false;
            for (const Box2 &b : obstacles) in_obstacle |= inside(corners(b), {s.x, s.y});
            inside_scans += in_obstacle;
            for (size_t k = 0; k < 9; ++k) {
                const double angle = s.yaw + env.beam_angle(k);
                const double ref = ref_range(obstacles, h, {s.x, s.y}, angle, max_range);
                const double got = env.ranges()[k];
                const double err = std::abs(got - ref);
                max_err = std::max(max_err, err);
                ++beams;
                if (ref >= max_range) {
                    ++capped;
                    if (got != max_range) ++bad;  // nothing within range reads exactly 10
                }
                const double walls = ray_walls(h, {s.x, s.y}, {std::cos(angle), std::sin(angle)});
                if (ref < std::min(walls, max_range)) ++obstacle_hits;
                if (in_obstacle) {
                    EXPECT_EQ(got, 0.0);
                }
                if (err > 1e-5 && ++bad <= 10)
                    ADD_FAILURE() << "seed " << seed << " pose (" << s.x << ", " << s.y << ", "
                                  << s.yaw << ") beam " << k << ": got " << got << ", reference "
                                  << ref;
            }
        }
    }
    std::printf(
        "[   info   ] %zu beams, max |range - reference| = %.3g m, %zu capped, "
        "%zu obstacle hits, %zu scans from inside an obstacle\n",
        beams, max_err, capped, obstacle_hits, inside_scans);
    EXPECT_EQ(beams, 90000u);
    EXPECT_EQ(bad, 0u);
    EXPECT_LE(max_err, 1e-5);
    // The sample has to exercise every branch for the comparison to mean something.
    EXPECT_GT(capped, 500u);
    EXPECT_GT(obstacle_hits, 20000u);
    EXPECT_GT(inside_scans, 100u);
}

TEST(AuvRangeFinder, ExactRayBoxRangeAgainstReference) {
    // ray_box_range takes the direction itself, so exactly diagonal rays are possible.
    const double k = std::sqrt(0.5);
    struct Case {
        Box2 box;
        V2 o, u;
        double expected;
    };
    const Case cases[] = {
        // Through the corner (1.5, 1.5) into the interior.
        {{2, 2, 1, 1, 0}, {0, 0}, {k, k}, 1.5 / k},
        // Touching only the corner (1.5, 1.5) of a box below the diagonal, and of one above
        // it: a single touching point counts as a hit (slab method: t_in == t_out).
        {{2, 1, 1, 1, 0}, {0, 0}, {k, k}, 1.5 / k},
        {{1, 2, 1, 1, 0}, {0, 0}, {k, k}, 1.5 / k},
        // Along the top edge y = 0.5 and the bottom edge y = -0.5: the edge is hit.
        {{2, 0, 1, 1, 0}, {0, 0.5}, {1, 0}, 1.5},
        {{2, 0, 1, 1, 0}, {0, -0.5}, {1, 0}, 1.5},
        // Along an edge's line but starting past the box: a miss.
        {{2, 0, 1, 1, 0}, {3, 0.5}, {1, 0}, kInf},
        // Just outside the edge: a miss; just inside: a hit.
        {{2, 0, 1, 1, 0}, {0, 0.5 + 1e-12}, {1, 0}, kInf},
        {{2, 0, 1, 1, 0}, {0, 0.5 - 1e-12}, {1, 0}, 1.5},
        // Starting on the boundary or inside reads 0.
        {{2, 0, 1, 1, 0}, {2, 0.5}, {1, 0}, 0.0},
        {{2, 0, 1, 1, 0}, {2.1, -0.2}, {0, -1}, 0.0},
        // Pointing away.
        {{2, 0, 1, 1, 0}, {0, 0}, {-1, 0}, kInf},
        // Head-on into the corner of a diamond (yaw 45 degrees).
        {{3, 0, 1, 1, kPi / 4}, {0, 0}, {1, 0}, 3 - k},
        // An elongated box hit on its long face, and the same box turned upright.
        {{0, 3, 4, 0.5, 0}, {0.7, 0}, {0, 1}, 2.75},
        {{0, 3, 4, 0.5, kPi / 2}, {0, 0}, {0, 1}, 1.0},
    };
    for (const Case &c : cases) {
        const double got = ray_box_range(c.box, c.o.x, c.o.y, c.u.x, c.u.y);
        const double ref = ray_polygon(corners(c.box), c.o, c.u);
        SCOPED_TRACE("box (" + std::to_string(c.box.x) + ", " + std::to_string(c.box.y) +
                     ") from (" + std::to_string(c.o.x) + ", " + std::to_string(c.o.y) + ")");
        if (std::isinf(c.expected)) {
            EXPECT_TRUE(std::isinf(got)) << got;
            EXPECT_TRUE(std::isinf(ref)) << ref;
        } else {
            EXPECT_NEAR(got, c.expected, 1e-12);
            EXPECT_NEAR(ref, c.expected, 1e-12);
        }
    }
}

TEST(AuvRangeFinder, GrazingAndCornersOnHandBuiltLayouts) {
    AuvPool env(params_with_obstacles(3));
    const double h = 5, k = std::sqrt(0.5);
    // A unit box on the x axis, a diamond on the negative x axis, one on the diagonal.
    const std::vector<Box2> layout = {{2, 0, 1, 1, 0}, {-3, 0, 1, 1, kPi / 4}, {2, 2, 1, 1, 0}};
    env.set_layout(layout, -4, 4);
    auto centre_beam = [&](double x, double y, double yaw) {
        AuvState s;
        s.x = x;
        s.y = y;
        s.yaw = yaw;
        env.set_state(s);
        const double ref = ref_range(layout, h, {x, y}, yaw + env.beam_angle(4), 10);
        EXPECT_NEAR(env.ranges()[4], ref, 1e-5) << "(" << x << ", " << y << ", " << yaw << ")";
        return env.ranges()[4];
    };
    // Yaw 0 gives the exact direction (1, 0). The ray along the top edge y = 0.5 of box 0
    // touches it along the whole edge: touching is a hit, at the near corner.
    EXPECT_NEAR(centre_beam(0, 0.5, 0), 1.5, 1e-12);
    EXPECT_NEAR(centre_beam(0, -0.5, 0), 1.5, 1e-12);
    // A hair outside, the ray passes the box and meets the wall x = 5.
    EXPECT_NEAR(centre_beam(0, 0.5 + 1e-9, 0), 5.0, 1e-12);
    EXPECT_NEAR(centre_beam(0, 0.5 - 1e-9, 0), 1.5, 1e-12);
    // On the edge's line beyond the box: the wall.
    EXPECT_NEAR(centre_beam(3, 0.5, 0), 2.0, 1e-12);
    // Starting on the box's edge or inside it reads 0.
    EXPECT_EQ(centre_beam(2, 0.5, 0), 0.0);
    EXPECT_EQ(centre_beam(2.2, 0.1, 1.0), 0.0);
    // Head-on into the diamond's corner at x = -3 + sqrt(1/2), looking along -x (the ray
    // enters the interior, so an ulp in the direction changes nothing).
    EXPECT_NEAR(centre_beam(0, 0, kPi), 3 - k, 1e-12);
    // Through the corner (1.5, 1.5) of box 2 into its interior, along the diagonal.
    EXPECT_NEAR(centre_beam(0, 0, kPi / 4), 1.5 / k, 1e-12);
    // The diagonal y = x + 1.2 passes above box 2 and meets the wall y = 5 at x = 3.8.
    EXPECT_NEAR(centre_beam(-1.2, 0, kPi / 4), 5 / k, 1e-12);
    // Nothing within 10 m: from (4, -4) toward the pool corner (-5, 5), 12.7 m away.
    EXPECT_EQ(centre_beam(4, -4, 3 * kPi / 4), 10.0);
    // Touching single points only: the line y = x - 1 touches box 0's corner (1.5, 0.5)
    // and box 2's corner (2.5, 1.5) without entering either. The direction (cos, sin)(pi/4)
    // is within an ulp of the diagonal, so whether each point is touched is decided by
    // rounding; centre_beam asserts that the library and the reference (touching = hit)
    // agree within 1e-5, whichever of sqrt 2, 2 sqrt 2 or the wall (4.5 sqrt 2) it is.
    const double touch = centre_beam(0.5, -0.5, kPi / 4);
    EXPECT_TRUE(std::abs(touch - 1 / k) < 1e-9 || std::abs(touch - 2 / k) < 1e-9 ||
                std::abs(touch - 4.5 / k) < 1e-9)
        << touch;
    // Every beam of a scan from the origin, against the reference.
    AuvState s;
    env.set_state(s);
    for (size_t b = 0; b < 9; ++b)
        EXPECT_NEAR(env.ranges()[b], ref_range(layout, h, {0, 0}, env.beam_angle(b), 10), 1e-12)
            << b;
}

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
