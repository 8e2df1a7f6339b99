#include "core/loop/calibration_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace cac {

double binomial_cdf(uint64_t k, uint64_t n, double p) {
    if (k >= n || p <= 0.0) return 1.0;
    if (p >= 1.0) return 0.0;
    // Each term in logs: exp of it underflows harmlessly to 0 where n is large.
    const double lp = std::log(p), lq = std::log1p(-p), ln_fact_n = std::lgamma(double(n) + 1);
    double sum = 0.0;
    for (uint64_t i = 0; i <= k; ++i) {
        const double log_term = ln_fact_n - std::lgamma(double(i) + 1) -
                                std::lgamma(double(n - i) + 1) + double(i) * lp +
                                double(n - i) * lq;
        sum += std::exp(log_term);
    }
    return std::min(sum, 1.0);
}

double clopper_pearson_upper(uint64_t k, uint64_t n, double confidence) {
    if (n == 0 || k >= n) return 1.0;
    // binomial_cdf falls as p rises: bisect for the p where it crosses 1 - confidence.
    const double alpha = 1.0 - confidence;
    double lo = double(k) / double(n), hi = 1.0;
    for (int i = 0; i < 100; ++i) {
        const double mid = 0.5 * (lo + hi);
        if (binomial_cdf(k, n, mid) > alpha)
            lo = mid;
        else
            hi = mid;
    }
    return hi;
}

namespace {

// Indices sorted by decreasing score.
std::vector<size_t> by_score_descending(const std::vector<float> &score) {
    std::vector<size_t> order(score.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return score[a] > score[b]; });
    return order;
}

}  // namespace

ThresholdChoice choose_threshold(const std::vector<float> &score, const std::vector<uint8_t> &bad,
                                 double epsilon, double confidence, double floor) {
    ThresholdChoice choice;
    if (epsilon <= 0.0) return choice;
    // With no bad outcome among n, the bound passes once (1 - epsilon)^n <= 1 - confidence.
    const double n_min = std::ceil(std::log(1.0 - confidence) / std::log1p(-epsilon));
    const std::vector<size_t> order = by_score_descending(score);
    uint64_t n = 0, k = 0;
    for (size_t i = 0; i < order.size();) {
        const float t = score[order[i]];
        if (double(t) < floor) break;
        for (; i < order.size() && score[order[i]] == t; ++i) {
            ++n;
            k += bad[order[i]] ? 1 : 0;
        }
        if (double(n) < n_min) continue;  // not yet a hypothesis of the sequence
        if (binomial_cdf(k, n, epsilon) > 1.0 - confidence) break;
        choice.found = true;
        choice.threshold = double(t);
        choice.certified = n;
        choice.certified_bad = k;
    }
    if (choice.found)
        choice.risk_bound =
            clopper_pearson_upper(choice.certified_bad, choice.certified, confidence);
    return choice;
}

double auroc_good(const std::vector<float> &score, const std::vector<uint8_t> &bad) {
    const size_t n = score.size();
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return score[a] < score[b]; });
    // Mann-Whitney: the rank sum of the good ones, ties at their average rank.
    double rank_sum_good = 0.0;
    uint64_t good = 0;
    for (size_t i = 0; i < n;) {
        size_t j = i;
        while (j < n && score[order[j]] == score[order[i]]) ++j;
        const double mid_rank = 0.5 * double(i + 1 + j);  // ranks i+1 .. j
        for (size_t q = i; q < j; ++q)
            if (!bad[order[q]]) {
                rank_sum_good += mid_rank;
                ++good;
            }
        i = j;
    }
    const uint64_t worse = n - good;
    if (good == 0 || worse == 0) return -1.0;
    return (rank_sum_good - 0.5 * double(good) * double(good + 1)) / (double(good) * double(worse));
}

}  // namespace cac
