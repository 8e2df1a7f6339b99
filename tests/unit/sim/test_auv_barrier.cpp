// auv_pool's ablations of the blind side. barrier=clearance: the barrier follows the hull's
// true clearance, the observation stays the beams' own, and the default keeps the shortest
// beam. previous_scan=K: the observation also carries the scan of K steps before.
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

// The start corner is start_offset = 1 m from two walls, so the hull's clearance there is
// about 0.6 m: with the default 1 m margin the clearance barrier is negative at every start,
// and the ablation needs a margin below that (its runs use 0.5).
TEST(AuvBarrier, ClearanceBarrierNeedsAMarginBelowTheStartsClearance) {
    AuvPool plain = make_pool("barrier=clearance"),
            matched = make_pool("barrier=clearance;safety_distance=0.5");
    std::vector<float> obs(plain.obs_dim());
    float h_plain, h_matched, l;
    double lowest = 10.0, highest = 0.0;
    for (uint64_t seed = 1; seed <= 200; ++seed) {
        plain.reset(seed, obs.data(), &h_plain, &l);
        matched.reset(seed, obs.data(), &h_matched, &l);
        const double c = matched.world().hull_clearance();
        lowest = std::min(lowest, c);
        highest = std::max(highest, c);
        EXPECT_LT(h_plain, 0.0f) << "seed " << seed;
        EXPECT_GT(h_matched, 0.0f) << "seed " << seed;
    }
    EXPECT_GT(lowest, 0.5);
    EXPECT_LT(highest, 1.0);
}

// Against a record of the default pool's own scans: entries 17..25 are the ranges of K steps
// before (the first scan for the first K steps), the first 17 are the default's, and the
// barrier is unchanged.
TEST(AuvPreviousScan, CarriesTheScanOfKStepsBefore) {
    for (uint32_t K : {1u, 15u}) {
        AuvPool plain = make_pool(""), memo = make_pool("previous_scan=" + std::to_string(K));
        ASSERT_EQ(memo.obs_dim(), 26u);
        std::vector<float> op(17), om(26);
        float hp, hm, lp, lm;
        int checked = 0;
        for (uint64_t seed = 1; seed <= 3; ++seed) {
            plain.reset(seed, op.data(), &hp, &lp);
            memo.reset(seed, om.data(), &hm, &lm);
            std::vector<std::vector<float>> scans{std::vector<float>(op.begin(), op.begin() + 9)};
            for (size_t t = 0;; ++t) {
                ASSERT_TRUE(std::equal(op.begin(), op.end(), om.begin())) << "step " << t;
                EXPECT_EQ(hp, hm);
                const std::vector<float> &past = scans[t >= K ? t - K : 0];
                ASSERT_TRUE(std::equal(past.begin(), past.end(), om.begin() + 17))
                    << "K " << K << " seed " << seed << " step " << t;
                ++checked;
                const float a[1] = {0.5f};
                const StepOutcome sp = plain.step(a, op.data(), &hp, &lp);
                memo.step(a, om.data(), &hm, &lm);
                scans.emplace_back(op.begin(), op.begin() + 9);
                if (sp.terminated || t > 300) break;
            }
        }
        EXPECT_GT(checked, 3 * int(K) + 10);
    }
}

TEST(AuvPreviousScan, BadStateRangeIsRefusedAndChangesNothing) {
    AuvPool memo = make_pool("previous_scan=3");
    std::vector<float> obs(26), before(26);
    float h, l;
    memo.reset(4, obs.data(), &h, &l);
    std::vector<double> state(memo.state_size());
    ASSERT_EQ(state.size(), 14u + 5 * 9 + 3 * 9);
    memo.get_state(state.data());
    const std::vector<double> good = state;
    memo.observe(before.data(), &h, &l);
    for (double bad : {-0.5, 11.0}) {
        state = good;
        state.back() = bad;
        try {
            memo.set_state(state.data(), obs.data(), &h, &l);
            ADD_FAILURE() << bad << " accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
            EXPECT_NE(std::string(e.what()).find("previous scan[26]"), std::string::npos)
                << e.what();
        }
        std::vector<double> now(memo.state_size());
        memo.get_state(now.data());
        EXPECT_EQ(now, good);
    }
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
