// The stage-2 restricted actor direction (docs/method.md, "Stage 2: the restricted update").
// Stage 2 keeps the safety loss J1 from getting worse while it descends the navigation loss
// J2: the actor moves along
//
//     e* = argmax_e  e . g2   s.t.  constraint(e, g1),  ||e|| <= ||g2||
//
// with g1 = grad J1 and g2 = grad J2 over the flattened actor parameters. The problem is a
// linear objective over a convex set, so it has closed forms; they are implemented here, in
// one place, because the naive "project g2 onto the constraint, then clip to ||g2||" is not
// the optimum once the threshold is positive (see tests/unit/rl/test_restrict.cpp).
#ifndef CAC_CORE_RESTRICT_H
#define CAC_CORE_RESTRICT_H

#include <cstddef>

namespace cac {

enum class RestrictMode {
    Zero,  // e . g1 >= 0 (paper Eq. 10)
    Dot,   // e . g1 >= delta
    Cos,   // cos(e, g1) >= delta, delta in [0, 1); e = 0 counts as feasible
    None,  // unrestricted: e = g2 (the "W/o Re." baseline)
};

// Which case produced e; the trainer counts them for the training statistics.
enum class RestrictBranch {
    Unconstrained,  // g2 already satisfies the constraint: e = g2
    Projected,      // the constraint is active: e is on its boundary (or e = 0)
    Fallback,       // no e in the ball satisfies the constraint (Dot with delta > ||g1|| ||g2||)
};

struct RestrictConfig {
    RestrictMode mode = RestrictMode::Zero;
    double delta = 0;  // Dot: any finite value (> 0 in use); Cos: [0, 1); ignored otherwise
};

// g1 = grad of the safety loss J1, g2 = grad of the navigation loss J2 (n values each).
// Writes e (n values; must not alias g1 or g2). Allocation-free; sums are taken in double.
// Throws cac::Error(CAC_ERR_INVALID_ARG) for a delta outside its mode's range. The inputs
// are assumed finite (the trainer checks gradients before it gets here).
RestrictBranch restrict_direction(const RestrictConfig &cfg, const float *g1, const float *g2,
                                  float *e, size_t n);

}  // namespace cac

#endif
