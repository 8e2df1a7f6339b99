// The auv_pool range finder (sim/auv_world.h, the slab method) against ray/segment
// intersection with every rectangle edge (auv_geometry_reference.h, written from scratch).
// The beam angles the library reports are fed to the reference, and checked against the
// documented psi + (-60 + 15k) degrees on their own.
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

}  // namespace
}  // namespace sim
}  // namespace cac
