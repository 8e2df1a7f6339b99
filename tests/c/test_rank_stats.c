/* The rank statistics of examples/rank_stats.h against hand-computed values. */
#include <math.h>
#include <stdio.h>

#include "../../examples/rank_stats.h"

static int failures = 0;

static void near(double got, double want, const char *what) {
    if (!(fabs(got - want) <= 1e-12)) {
        printf("FAIL %s: got %.15g, want %.15g\n", what, got, want);
        ++failures;
    }
}

int main(void) {
    /* Ranks with a tie: 3.0 and 3.0 share ranks 2 and 3. */
    const double v[5] = {5.0, 3.0, 1.0, 3.0, 9.0};
    double r[5];
    const double want_r[5] = {4.0, 2.5, 1.0, 2.5, 5.0};
    int i;
    if (ranks(v, 5, r) != 0) ++failures;
    for (i = 0; i < 5; ++i) near(r[i], want_r[i], "ranks with a tie");

    {
        /* Monotone: +1; reversed: -1; constant: NAN. */
        const double a[4] = {1, 2, 3, 4}, up[4] = {10, 20, 25, 100}, down[4] = {4, 3, 2, 1},
                     flat[4] = {7, 7, 7, 7};
        near(spearman(a, up, 4), 1.0, "spearman monotone");
        near(spearman(a, down, 4), -1.0, "spearman reversed");
        if (!isnan(spearman(a, flat, 4))) printf("FAIL spearman of a constant\n"), ++failures;
    }
    {
        /* a = 1..5, b = 2 1 4 3 5: sum d^2 = 1+1+1+1+0 = 4, rho = 1 - 6*4/(5*24) = 0.8. */
        const double a[5] = {1, 2, 3, 4, 5}, b[5] = {2, 1, 4, 3, 5};
        near(spearman(a, b, 5), 0.8, "spearman by hand");
    }
    {
        /* Positives score 0.9, 0.4 (tied with a negative), negatives 0.4, 0.1:
         * pairs (0.9>0.4), (0.9>0.1), (0.4=0.4: half), (0.4>0.1) -> 3.5 / 4. */
        const double s[4] = {0.9, 0.4, 0.4, 0.1};
        const int y[4] = {1, 1, 0, 0};
        const int one[2] = {1, 1};
        near(auroc(s, y, 4), 0.875, "auroc with a tie");
        if (!isnan(auroc(s, one, 2))) printf("FAIL auroc of one class\n"), ++failures;
    }
    printf("%s (%d failures)\n", failures ? "FAILED" : "passed", failures);
    return failures ? 1 : 0;
}
