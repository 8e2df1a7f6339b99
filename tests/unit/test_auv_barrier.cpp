// auv_pool's barrier=clearance ablation: the barrier follows the hull's true clearance, the
// observation stays the beams' own, and the default keeps the shortest beam.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/common/options.h"
#include "sim/auv_pool.h"

namespace cac {
namespace sim {
namespace {

AuvPool make_pool(const std::string &options) {
    Options o(options.c_str());
    return AuvPool(auv_pool_params(o));
}

TEST(AuvBarrier, ClearanceBarrierFollowsTheHullAndLeavesTheObservation) {
    AuvPool beams = make_pool(""), clear = make_pool("barrier=clearance");
    const size_t O = beams.obs_dim();
    std::vector<float> ob(O), oc(O);
    float hb, hc, lb, lc;
    int compared = 0, differ = 0;
    for (uint64_t seed = 1; seed <= 5; ++seed) {
        beams.reset(seed, ob.data(), &hb, &lb);
        clear.reset(seed, oc.data(), &hc, &lc);
        for (int t = 0; t < 400; ++t) {
            ASSERT_EQ(ob, oc) << "seed " << seed << " step " << t;
            const double c = clear.world().hull_clearance();
            EXPECT_FLOAT_EQ(hc, float(5.0 * (c * c - 1.0)));
            double dmin = 10.0;
            for (size_t k = 0; k < 9; ++k) dmin = std::min(dmin, double(ob[k]) * 10.0);
            // The beams' barrier from the observation's own ranges (to float rounding).
            EXPECT_NEAR(hb, 5.0 * (dmin * dmin - 1.0), 1e-3 * (1 + dmin * dmin));
            ++compared;
            differ += hb != hc;
            // Turning one way all the time, so the hull passes walls and obstacles.
            const float a[1] = {0.6f};
            const StepOutcome sb = beams.step(a, ob.data(), &hb, &lb);
            const StepOutcome sc = clear.step(a, oc.data(), &hc, &lc);
            ASSERT_EQ(sb.terminated, sc.terminated);
            if (sb.terminated) {
                // Contact: both barriers call it unsafe.
                if (sb.collided) {
                    EXPECT_TRUE(hb < 0 && hc < 0);
                }
                break;
            }
        }
    }
    EXPECT_GT(compared, 400);
    EXPECT_GT(differ, compared / 2);
}

TEST(AuvBarrier, BadValueNamesTheOption) {
    try {
        make_pool("barrier=sonar");
        ADD_FAILURE() << "barrier=sonar was accepted";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
        EXPECT_NE(std::string(e.what()).find("'barrier'"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace sim
}  // namespace cac
