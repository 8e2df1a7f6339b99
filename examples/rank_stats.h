/* Rank statistics of the certify examples and experiments/auv_certificate_check.c, in a
 * header of their own so that tests/c/test_rank_stats.c checks them against hand-computed
 * values. C99, no state. */
#ifndef CAC_EXAMPLES_RANK_STATS_H
#define CAC_EXAMPLES_RANK_STATS_H

#include <math.h>
#include <stdlib.h>

/* Average ranks (1-based; tied values share the mean of their ranks) of v[0..n) into r.
 * Returns 0, or -1 when out of memory. */
static inline int ranks(const double *v, size_t n, double *r) {
    size_t i, j, k;
    size_t *idx = malloc((n ? n : 1) * sizeof *idx);
    if (!idx) return -1;
    for (i = 0; i < n; ++i) idx[i] = i;
    for (i = 1; i < n; ++i) { /* insertion sort of indices by value: n is a few thousand */
        k = idx[i];
        for (j = i; j > 0 && v[idx[j - 1]] > v[k]; --j) idx[j] = idx[j - 1];
        idx[j] = k;
    }
    for (i = 0; i < n; i = j) {
        for (j = i + 1; j < n && v[idx[j]] == v[idx[i]]; ++j) {
        }
        for (k = i; k < j; ++k) r[idx[k]] = 0.5 * (double)(i + j + 1);
    }
    free(idx);
    return 0;
}

/* Spearman's rank correlation of a and b (NAN if either is constant or n < 2). */
static inline double spearman(const double *a, const double *b, size_t n) {
    double *ra = malloc((n ? n : 1) * sizeof *ra), *rb = malloc((n ? n : 1) * sizeof *rb);
    double ma = 0, mb = 0, sab = 0, saa = 0, sbb = 0, r = NAN;
    size_t i;
    if (ra && rb && n > 1 && ranks(a, n, ra) == 0 && ranks(b, n, rb) == 0) {
        for (i = 0; i < n; ++i) ma += ra[i], mb += rb[i];
        ma /= (double)n, mb /= (double)n;
        for (i = 0; i < n; ++i) {
            sab += (ra[i] - ma) * (rb[i] - mb);
            saa += (ra[i] - ma) * (ra[i] - ma);
            sbb += (rb[i] - mb) * (rb[i] - mb);
        }
        if (saa > 0 && sbb > 0) r = sab / sqrt(saa * sbb);
    }
    free(ra);
    free(rb);
    return r;
}

/* Area under the ROC curve of `score` as a predictor of label != 0: the chance that a random
 * positive scores above a random negative, ties counting half (Mann-Whitney). NAN without
 * both classes. */
static inline double auroc(const double *score, const int *label, size_t n) {
    double *r = malloc((n ? n : 1) * sizeof *r), sum = 0, auc = NAN;
    size_t i, pos = 0;
    if (r && ranks(score, n, r) == 0) {
        for (i = 0; i < n; ++i)
            if (label[i]) sum += r[i], ++pos;
        if (pos > 0 && pos < n)
            auc = (sum - 0.5 * (double)pos * (double)(pos + 1)) / ((double)pos * (double)(n - pos));
    }
    free(r);
    return auc;
}

#endif
