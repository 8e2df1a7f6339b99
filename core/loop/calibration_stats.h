// The statistics of calibration: binomial tail bounds (Clopper-Pearson), the fixed-sequence
// choice of a certification threshold, and the AUROC of a score for a binary outcome.
#ifndef CAC_CORE_CALIBRATION_STATS_H
#define CAC_CORE_CALIBRATION_STATS_H

#include <cstddef>
#include <cstdint>
#include <vector>

namespace cac {

// P(X <= k) for X ~ Binomial(n, p).
double binomial_cdf(uint64_t k, uint64_t n, double p);

// The one-sided upper Clopper-Pearson bound on p after k events in n trials at confidence
// (the p at which P(X <= k) = 1 - confidence; 1 when k = n or n = 0).
double clopper_pearson_upper(uint64_t k, uint64_t n, double confidence);

struct ThresholdChoice {
    bool found = false;    // some threshold passed
    double threshold = 2;  // > 1 when none did
    uint64_t certified = 0, certified_bad = 0;
    double risk_bound = 1;  // Clopper-Pearson bound at the chosen threshold
};

// Fixed-sequence testing from the highest score down: each distinct score t, in decreasing
// order, is tested for P(bad | score >= t) <= epsilon with a one-sided Clopper-Pearson test at
// `confidence`; testing starts at the first t whose count could pass with no bad outcome (a
// choice made from the scores alone, not the outcomes, so the family-wise level holds) and
// stops at the first failure or below `floor` (a bound fixed in advance: the sequence is
// cut there, which keeps its level). The threshold is the last t that passed.
ThresholdChoice choose_threshold(const std::vector<float> &score, const std::vector<uint8_t> &bad,
                                 double epsilon, double confidence, double floor = 0.0);

// Area under the ROC curve of `score` for the outcome good = !bad (ties count one half);
// -1 when every outcome is the same.
double auroc_good(const std::vector<float> &score, const std::vector<uint8_t> &bad);

}  // namespace cac

#endif
