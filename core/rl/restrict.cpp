#include "core/rl/restrict.h"

#include <algorithm>
#include <cmath>

#include "core/common/error.h"
#include "core/common/options.h"

namespace cac {
namespace {

// Below this fraction of ||g2|| the component of g2 orthogonal to g1 is rounding noise: its
// direction means nothing, so the cases below treat it as p = 0.
constexpr double kNegligible = 1e-12;

struct Dots {
    double g1g2 = 0, g1g1 = 0, g2g2 = 0;
};

// Float gradients with ~1e5 entries lose several digits when summed in float; the decisions
// below (sign of g2.g1, infeasibility) depend on these sums, so they are taken in double.
Dots dots(const float *g1, const float *g2, size_t n) {
    Dots d;
    for (size_t i = 0; i < n; ++i) {
        const double a = g1[i], b = g2[i];
        d.g1g2 += a * b;
        d.g1g1 += a * a;
        d.g2g2 += b * b;
    }
    return d;
}

void copy(const float *src, float *dst, size_t n) {
    std::copy(src, src + n, dst);
}

void zero(float *e, size_t n) {
    std::fill(e, e + n, 0.0f);
}

// Writes p = g2 - (g2.g1/||g1||^2) g1 into e (rounded to float) and returns the norm of
// p' = p - corr g1, the float p re-orthogonalized against g1 (*corr = p.g1/||g1||^2). When g2
// is nearly parallel to g1, p is a small difference of large numbers and its float rounding
// is not orthogonal to g1; the second Gram-Schmidt step removes that, so the constraint holds
// to rounding of e itself. Callers then use p' through combine() without another buffer.
// Needs g1g1 > 0.
double residual(const float *g1, const float *g2, float *e, size_t n, const Dots &d, double *corr) {
    const double k = d.g1g2 / d.g1g1;
    double pg1 = 0, pp = 0;
    for (size_t i = 0; i < n; ++i) {
        const float p = float(double(g2[i]) - k * double(g1[i]));
        e[i] = p;
        pg1 += double(p) * double(g1[i]);
        pp += double(p) * double(p);
    }
    *corr = pg1 / d.g1g1;
    return std::sqrt(std::max(pp - pg1 * pg1 / d.g1g1, 0.0));
}

// e <- a g1 + b p' with p' = e - corr g1 (e holds p from residual()).
void combine(double a, double b, double corr, const float *g1, float *e, size_t n) {
    const double c1 = a - b * corr;
    for (size_t i = 0; i < n; ++i) e[i] = float(c1 * double(g1[i]) + b * double(e[i]));
}

// max e.g2 s.t. e.g1 >= c, ||e|| <= ||g2||. Zero mode is c = 0.
RestrictBranch restrict_dot(double c, const float *g1, const float *g2, float *e, size_t n) {
    const Dots d = dots(g1, g2, n);
    // g2 itself is feasible and is the best point of the ball. This also covers g1 = 0 when
    // c <= 0: then every e has e.g1 = 0 >= c.
    if (d.g1g2 >= c) {
        copy(g2, e, n);
        return RestrictBranch::Unconstrained;
    }
    // The largest e.g1 over the ball is ||g1|| ||g2||, reached at e = ||g2|| g1/||g1||; if it
    // is below c nothing is feasible and the trainer takes that safest step of the allowed
    // length (and counts it). With g1 = 0 every step leaves J1 unchanged to first order, so
    // all are equally safe and the tie goes to the best one for J2: e = g2. The c > 0 test
    // keeps rounding in c^2 vs ||g1||^2 ||g2||^2 from declaring a c < 0 case infeasible
    // (a < c < 0 implies c^2 < a^2 <= ||g1||^2 ||g2||^2).
    if (c > 0 && c * c > d.g1g1 * d.g2g2) {
        if (d.g1g1 == 0) {
            copy(g2, e, n);
        } else {
            const double s = std::sqrt(d.g2g2 / d.g1g1);
            for (size_t i = 0; i < n; ++i) e[i] = float(s * double(g1[i]));
        }
        return RestrictBranch::Fallback;
    }
    // Here g1 != 0 (g1 = 0 with a = 0 < c means c > 0, handled above). g2 is infeasible, so by
    // convexity the optimum has e.g1 = c: e = (c/||g1||^2) g1 + q with q orthogonal to g1 and
    // ||q||^2 <= ||g2||^2 - c^2/||g1||^2; e.g2 grows with q.g2 = q.p, so q points along p with
    // the largest allowed length. For c = 0 this is Eq. 10's ||g2|| p/||p||.
    double corr = 0;
    const double pnorm = residual(g1, g2, e, n, d, &corr);
    const double first = c / d.g1g1;
    if (pnorm <= kNegligible * std::sqrt(d.g2g2)) {
        // g2 is a multiple of g1: every q gives the same e.g2 = c (g2.g1)/||g1||^2, so take
        // q = 0 (the shortest step). For c = 0 that is e = 0.
        combine(first, 0.0, 0.0, g1, e, n);
        return RestrictBranch::Projected;
    }
    const double rest = std::sqrt(std::max(d.g2g2 - c * c / d.g1g1, 0.0));
    combine(first, rest / pnorm, corr, g1, e, n);
    return RestrictBranch::Projected;
}

// max e.g2 s.t. cos(e, g1) >= delta (a convex cone around g1, apex e = 0 included),
// ||e|| <= ||g2||.
RestrictBranch restrict_cos(double delta, const float *g1, const float *g2, float *e, size_t n) {
    const Dots d = dots(g1, g2, n);
    // cos(e, 0) is undefined; with g1 = 0 no step changes J1 to first order, so nothing is
    // restricted. g2 = 0 is the apex, which is feasible: it passes the test below.
    const double n1 = std::sqrt(d.g1g1), n2 = std::sqrt(d.g2g2);
    if (d.g1g1 == 0 || d.g1g2 >= delta * n1 * n2) {
        copy(g2, e, n);
        return RestrictBranch::Unconstrained;
    }
    // g2 is outside the cone. The best unit direction of the cone for e.g2 lies on its
    // boundary in the plane of g1 and g2: u = delta g1/||g1|| + sqrt(1 - delta^2) p/||p||.
    double corr = 0;
    const double pnorm = residual(g1, g2, e, n, d, &corr);
    if (pnorm <= kNegligible * n2) {
        // g2 points against g1 (cos = -1; cos = +1 passed above): every cone direction u has
        // u.g2 = -delta ||g2|| <= 0, so the apex e = 0 is optimal.
        zero(e, n);
        return RestrictBranch::Projected;
    }
    const double s = std::sqrt(1.0 - delta * delta);
    // u.g2 = delta (g2.g1)/||g1|| + sqrt(1 - delta^2) ||p|| (p.g2 = ||p||^2). If it is
    // negative, every nonzero feasible e makes J2 worse and the optimum over the convex set
    // (which contains 0) is e = 0; moving along ||g2|| u would be an ascent of J2.
    if (delta * d.g1g2 / n1 + s * pnorm < 0) {
        zero(e, n);
        return RestrictBranch::Projected;
    }
    combine(n2 * delta / n1, n2 * s / pnorm, corr, g1, e, n);
    return RestrictBranch::Projected;
}

}  // namespace

RestrictBranch restrict_direction(const RestrictConfig &cfg, const float *g1, const float *g2,
                                  float *e, size_t n) {
    switch (cfg.mode) {
        case RestrictMode::None:
            copy(g2, e, n);
            return RestrictBranch::Unconstrained;
        case RestrictMode::Zero:
            return restrict_dot(0.0, g1, g2, e, n);
        case RestrictMode::Dot:
            if (!std::isfinite(cfg.delta))
                fail(CAC_ERR_INVALID_ARG, "restrict: dot threshold must be finite");
            return restrict_dot(cfg.delta, g1, g2, e, n);
        case RestrictMode::Cos:
            // delta < 0 would make the feasible set a non-convex complement of a cone, where
            // the closed form is not the optimum.
            if (!(cfg.delta >= 0 && cfg.delta < 1))
                fail(CAC_ERR_INVALID_ARG,
                     "restrict: cos threshold " + format_double(cfg.delta) + " is outside [0, 1)");
            return restrict_cos(cfg.delta, g1, g2, e, n);
    }
    fail(CAC_ERR_INTERNAL, "restrict: unknown mode");
}

}  // namespace cac
