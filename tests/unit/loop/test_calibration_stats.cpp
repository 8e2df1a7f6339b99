// The statistics behind cac_calibrate against brute force: the binomial CDF against exact
// sums, the Clopper-Pearson bound against its defining equation and the known zero-event
// closed form, the fixed-sequence threshold against a direct search, and the AUROC against
// counting pairs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "core/common/rng.h"
#include "core/loop/calibration_stats.h"

namespace cac {
namespace {

// P(X <= k) by summing products of probabilities directly (small n only).
double cdf_brute(uint64_t k, uint64_t n, double p) {
    double sum = 0;
    for (uint64_t i = 0; i <= k && i <= n; ++i) {
        double c = 1;
        for (uint64_t j = 0; j < i; ++j) c = c * double(n - j) / double(j + 1);
        sum += c * std::pow(p, double(i)) * std::pow(1 - p, double(n - i));
    }
    return sum;
}

TEST(CalibrationStats, BinomialCdfMatchesDirectSums) {
    for (uint64_t n : {1u, 5u, 20u, 60u})
        for (uint64_t k = 0; k <= n; k += 3)
            for (double p : {0.001, 0.01, 0.3, 0.9})
                EXPECT_NEAR(binomial_cdf(k, n, p), cdf_brute(k, n, p), 1e-12)
                    << "k " << k << " n " << n << " p " << p;
}

TEST(CalibrationStats, ClopperPearsonSolvesItsEquation) {
    // Zero events: the bound is 1 - (1 - confidence)^(1/n), the "rule of three" family.
    for (uint64_t n : {10u, 300u, 5000u})
        EXPECT_NEAR(clopper_pearson_upper(0, n, 0.95), 1 - std::pow(0.05, 1.0 / double(n)), 1e-9);
    for (uint64_t k : {1u, 4u, 30u}) {
        const double u = clopper_pearson_upper(k, 1000, 0.95);
        EXPECT_NEAR(binomial_cdf(k, 1000, u), 0.05, 1e-9);
        EXPECT_GT(u, double(k) / 1000);
    }
    EXPECT_EQ(clopper_pearson_upper(3, 3, 0.95), 1.0);
    EXPECT_EQ(clopper_pearson_upper(0, 0, 0.95), 1.0);
}

// The threshold a direct reading of the rule gives: walk distinct scores downward from the
// first whose count reaches n_min, keep the last where the bound is <= epsilon.
double threshold_brute(const std::vector<float> &s, const std::vector<uint8_t> &bad, double eps,
                       double conf) {
    std::vector<float> distinct(s);
    std::sort(distinct.begin(), distinct.end(), std::greater<float>());
    distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
    double chosen = 2;
    const double n_min = std::ceil(std::log(1 - conf) / std::log(1 - eps));
    for (float t : distinct) {
        uint64_t n = 0, k = 0;
        for (size_t i = 0; i < s.size(); ++i)
            if (s[i] >= t) ++n, k += bad[i];
        if (double(n) < n_min) continue;
        if (clopper_pearson_upper(k, n, conf) > eps) break;
        chosen = t;
    }
    return chosen;
}

TEST(CalibrationStats, ThresholdMatchesDirectSearch) {
    Rng rng(3);
    for (int trial = 0; trial < 20; ++trial) {
        // Scores on a coarse grid (ties), bad outcomes likelier at low scores.
        std::vector<float> s(2000);
        std::vector<uint8_t> bad(s.size());
        for (size_t i = 0; i < s.size(); ++i) {
            s[i] = float(std::floor(rng.uniform() * 200) / 200);
            bad[i] = rng.uniform() < 0.3 * (1 - s[i]) * (1 - s[i]) ? 1 : 0;
        }
        const ThresholdChoice c = choose_threshold(s, bad, 0.05, 0.9);
        EXPECT_EQ(c.threshold, threshold_brute(s, bad, 0.05, 0.9)) << "trial " << trial;
        if (c.found) {
            uint64_t n = 0, k = 0;
            for (size_t i = 0; i < s.size(); ++i)
                if (s[i] >= c.threshold) ++n, k += bad[i];
            EXPECT_EQ(c.certified, n);
            EXPECT_EQ(c.certified_bad, k);
            EXPECT_LE(c.risk_bound, 0.05);
        }
    }
}

TEST(CalibrationStats, ThresholdStopsAtTheFirstFailureAndNeedsEnoughStates) {
    // 100 states, all good: n_min at epsilon 0.01, confidence 0.95 is 299, so nothing passes.
    std::vector<float> s(100, 0.9f);
    std::vector<uint8_t> bad(100, 0);
    EXPECT_FALSE(choose_threshold(s, bad, 0.01, 0.95).found);
    EXPECT_GT(choose_threshold(s, bad, 0.01, 0.95).threshold, 1.0);
    // The top 400 are good, then a block of bad ones: the threshold stays above the block
    // even though many good states lie below it (the sequence stopped there).
    std::vector<float> s2;
    std::vector<uint8_t> b2;
    for (int i = 0; i < 400; ++i) s2.push_back(1.0f - 1e-4f * float(i)), b2.push_back(0);
    for (int i = 0; i < 50; ++i) s2.push_back(0.9f), b2.push_back(1);
    for (int i = 0; i < 5000; ++i) s2.push_back(0.5f), b2.push_back(0);
    const ThresholdChoice c = choose_threshold(s2, b2, 0.01, 0.95);
    ASSERT_TRUE(c.found);
    EXPECT_GT(c.threshold, 0.9);
    EXPECT_EQ(c.certified_bad, 0u);
    EXPECT_EQ(choose_threshold(s2, b2, 0.0, 0.95).found, false);  // epsilon 0: none
}

TEST(CalibrationStats, AurocCountsPairs) {
    Rng rng(9);
    std::vector<float> s(300);
    std::vector<uint8_t> bad(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
        s[i] = float(std::floor(rng.uniform() * 20));  // ties
        bad[i] = rng.uniform() < 0.02 * (20 - s[i]) ? 1 : 0;
    }
    double wins = 0, pairs = 0;
    for (size_t i = 0; i < s.size(); ++i)
        for (size_t j = 0; j < s.size(); ++j)
            if (!bad[i] && bad[j]) {
                pairs += 1;
                wins += s[i] > s[j] ? 1 : (s[i] == s[j] ? 0.5 : 0);
            }
    EXPECT_NEAR(auroc_good(s, bad), wins / pairs, 1e-12);
    EXPECT_EQ(auroc_good(s, std::vector<uint8_t>(s.size(), 0)), -1.0);
}

}  // namespace
}  // namespace cac
