// The closed forms of core/rl/restrict.cpp against the problem they solve,
//     max e.g2  s.t.  constraint(e, g1),  ||e|| <= ||g2||,
// checked directly: e must be feasible, and a brute-force search over feasible candidates
// (random points in and on the ball, points on the constraint boundary, perturbations of e)
// must never find a better one. Feasible + unbeatable is the definition of the optimum, so
// these tests do not depend on the formulas they check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/common/error.h"
#include "core/common/rng.h"
#include "core/rl/restrict.h"

namespace cac {
namespace {

using Vec = std::vector<double>;

double dot(const Vec &a, const Vec &b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
    return s;
}
double norm(const Vec &a) {
    return std::sqrt(dot(a, a));
}

Vec to_double(const std::vector<float> &v) {
    return Vec(v.begin(), v.end());
}
std::vector<float> to_float(const Vec &v) {
    return std::vector<float>(v.begin(), v.end());
}

Vec random_normal(Rng &rng, size_t n, double scale = 1.0) {
    Vec v(n);
    for (auto &x : v) x = scale * rng.normal();
    return v;
}

// A random unit vector orthogonal to u (u != 0).
Vec random_orthogonal_unit(Rng &rng, const Vec &u) {
    for (;;) {
        Vec q = random_normal(rng, u.size());
        const double k = dot(q, u) / dot(u, u);
        for (size_t i = 0; i < q.size(); ++i) q[i] -= k * u[i];
        const double nq = norm(q);
        if (nq > 1e-6) {
            for (auto &x : q) x /= nq;
            return q;
        }
    }
}

struct Problem {
    RestrictConfig cfg;
    Vec g1, g2;
};

// Exact feasibility (tol = 0) or with a tolerance relative to ||g1|| ||g2||.
bool feasible(const Problem &p, const Vec &e, double tol) {
    const double scale = norm(p.g1) * norm(p.g2);
    const double eg1 = dot(e, p.g1);
    switch (p.cfg.mode) {
        case RestrictMode::None:
            return true;
        case RestrictMode::Zero:
            return eg1 >= -tol * scale;
        case RestrictMode::Dot:
            return eg1 >= p.cfg.delta - tol * scale;
        case RestrictMode::Cos:
            return eg1 >= p.cfg.delta * norm(e) * norm(p.g1) - tol * scale;
    }
    return false;
}

// The branch the definition implies (computed independently of restrict.cpp).
RestrictBranch expected_branch(const Problem &p) {
    const double a = dot(p.g1, p.g2), n1 = norm(p.g1), n2 = norm(p.g2);
    switch (p.cfg.mode) {
        case RestrictMode::None:
            return RestrictBranch::Unconstrained;
        case RestrictMode::Zero:
            return a >= 0 ? RestrictBranch::Unconstrained : RestrictBranch::Projected;
        case RestrictMode::Dot:
            if (a >= p.cfg.delta) return RestrictBranch::Unconstrained;
            if (p.cfg.delta > n1 * n2) return RestrictBranch::Fallback;
            return RestrictBranch::Projected;
        case RestrictMode::Cos:
            return a >= p.cfg.delta * n1 * n2 ? RestrictBranch::Unconstrained
                                              : RestrictBranch::Projected;
    }
    return RestrictBranch::Unconstrained;
}

// Shrinks x into the ball of radius r.
void clip_to_ball(Vec &x, double r) {
    const double nx = norm(x);
    if (nx > r)
        for (auto &v : x) v *= r / nx;
}

// Best objective over feasible brute-force candidates; counts how many were feasible.
double brute_force_best(const Problem &p, const Vec &e, Rng &rng, int samples, int *n_feasible) {
    const size_t n = p.g1.size();
    const double r = norm(p.g2), n1sq = dot(p.g1, p.g1);
    double best = -INFINITY;
    int count = 0;
    auto consider = [&](const Vec &c) {
        if (norm(c) > r * (1 + 1e-12) || !feasible(p, c, 0.0)) return;
        ++count;
        best = std::max(best, dot(c, p.g2));
    };
    consider(Vec(n, 0.0));
    for (int s = 0; s < samples; ++s) {
        // On the sphere and inside the ball (radius ~ U^(1/n) is uniform in volume).
        Vec c = random_normal(rng, n);
        const double rad = (s % 2 == 0) ? r : r * std::pow(rng.uniform(), 1.0 / double(n));
        const double nc = norm(c);
        for (auto &x : c) x *= rad / nc;
        consider(c);
        // On the constraint boundary, where the optimum of an infeasible g2 lies.
        if (n1sq > 0) {
            const Vec q = random_orthogonal_unit(rng, p.g1);
            const double t = (s % 2 == 0) ? 1.0 : rng.uniform();
            Vec b(n);
            if (p.cfg.mode == RestrictMode::Zero || p.cfg.mode == RestrictMode::Dot) {
                const double c0 = p.cfg.mode == RestrictMode::Dot ? p.cfg.delta : 0.0;
                const double room = r * r - c0 * c0 / n1sq;
                if (room >= 0) {
                    for (size_t i = 0; i < n; ++i)
                        b[i] = c0 / n1sq * p.g1[i] + t * std::sqrt(room) * q[i];
                    // Rounding may put it a hair outside; pull it in so it still counts.
                    clip_to_ball(b, r * (1 - 1e-12));
                    for (size_t i = 0; i < n; ++i) b[i] += 1e-12 * r * p.g1[i] / std::sqrt(n1sq);
                    consider(b);
                }
            } else if (p.cfg.mode == RestrictMode::Cos) {
                // Slightly inside the cone (delta + 1e-9) so rounding does not reject it.
                const double d2 = std::min(p.cfg.delta + 1e-9, 1.0), sd2 = std::sqrt(1 - d2 * d2);
                for (size_t i = 0; i < n; ++i)
                    b[i] = t * r * (d2 * p.g1[i] / std::sqrt(n1sq) + sd2 * q[i]);
                consider(b);
            }
        }
        // Local search around e: in a convex problem no feasible neighbour may be better.
        {
            Vec c2 = e;
            const double sigma = r * std::pow(10.0, -1.0 - 4.0 * rng.uniform());
            for (auto &x : c2) x += sigma * rng.normal();
            clip_to_ball(c2, r);
            consider(c2);
        }
    }
    *n_feasible = count;
    return best;
}

// Runs one problem through restrict_direction and checks everything.
void check_problem(const Problem &p, Rng &rng, int samples, const char *label) {
    SCOPED_TRACE(label);
    const size_t n = p.g1.size();
    const std::vector<float> g1f = to_float(p.g1), g2f = to_float(p.g2);
    // The checks use the float inputs, the ones the function actually sees.
    const Problem pf{p.cfg, to_double(g1f), to_double(g2f)};
    std::vector<float> ef(n, 12345.0f);
    const RestrictBranch branch = restrict_direction(p.cfg, g1f.data(), g2f.data(), ef.data(), n);
    const Vec e = to_double(ef);
    const double r = norm(pf.g2);

    EXPECT_EQ(int(branch), int(expected_branch(pf)));
    EXPECT_LE(norm(e), r * (1 + 1e-6) + 1e-30);
    if (branch == RestrictBranch::Unconstrained) {
        for (size_t i = 0; i < n; ++i) EXPECT_EQ(ef[i], g2f[i]);
    }
    if (branch == RestrictBranch::Fallback) {
        // Nothing is feasible: e must be the safest step of the allowed length.
        const double n1 = norm(pf.g1);
        for (size_t i = 0; i < n; ++i) EXPECT_NEAR(e[i], r * pf.g1[i] / n1, 1e-6 * r);
        // No point of the ball has a larger e.g1.
        for (int s = 0; s < samples; ++s) {
            Vec c = random_normal(rng, n);
            const double nc = norm(c);
            for (auto &x : c) x *= r / nc;
            ASSERT_LE(dot(c, pf.g1), dot(e, pf.g1) + 1e-6 * n1 * r);
        }
        return;
    }
    EXPECT_TRUE(feasible(pf, e, 1e-5)) << "e.g1 = " << dot(e, pf.g1) << ", delta " << p.cfg.delta;
    int n_feasible = 0;
    const double best = brute_force_best(pf, e, rng, samples, &n_feasible);
    EXPECT_GT(n_feasible, samples / 10);  // the search did look at the feasible set
    EXPECT_LE(best, dot(e, pf.g2) + 1e-4 * r * r)
        << "brute force found a better feasible direction; branch " << int(branch);
}

// Random (g1, g2) pairs of several kinds in dimensions 2..6.
std::vector<std::pair<Vec, Vec>> make_pairs(uint64_t seed, int per_kind) {
    Rng rng(seed);
    std::vector<std::pair<Vec, Vec>> out;
    for (size_t n = 2; n <= 6; ++n) {
        for (int k = 0; k < per_kind; ++k) {
            const double s1 = std::pow(10.0, rng.uniform(-2, 2));
            const double s2 = std::pow(10.0, rng.uniform(-2, 2));
            // Independent directions.
            out.push_back({random_normal(rng, n, s1), random_normal(rng, n, s2)});
            // g2 against g1 (g2.g1 < 0).
            Vec g1 = random_normal(rng, n, s1), g2 = random_normal(rng, n, s2);
            if (dot(g1, g2) > 0)
                for (auto &x : g2) x = -x;
            out.push_back({g1, g2});
            // Nearly antiparallel: g2 = -k g1 + small noise.
            for (double eps : {1e-1, 1e-3}) {
                Vec h1 = random_normal(rng, n, s1);
                Vec h2(n);
                const double kk = s2 / s1;
                for (size_t i = 0; i < n; ++i) h2[i] = -kk * h1[i] + eps * s2 * rng.normal();
                out.push_back({h1, h2});
            }
            // Nearly parallel (a large dot threshold still makes these infeasible/projected).
            Vec p1 = random_normal(rng, n, s1), p2(n);
            for (size_t i = 0; i < n; ++i) p2[i] = 0.5 * s2 / s1 * p1[i] + 0.05 * s2 * rng.normal();
            out.push_back({p1, p2});
        }
    }
    return out;
}

int count_branches(const std::vector<RestrictBranch> &v, RestrictBranch b) {
    return int(std::count(v.begin(), v.end(), b));
}

TEST(RestrictNone, CopiesG2) {
    const std::vector<float> g1 = {1, 0, 0}, g2 = {-1, 2, 3};
    std::vector<float> e(3);
    const RestrictConfig cfg{RestrictMode::None, 0};
    EXPECT_EQ(restrict_direction(cfg, g1.data(), g2.data(), e.data(), 3),
              RestrictBranch::Unconstrained);
    EXPECT_EQ(e, g2);
}

TEST(RestrictZero, RandomPairsAreOptimal) {
    Rng rng(101);
    const auto pairs = make_pairs(1, 4);
    std::vector<RestrictBranch> seen;
    for (const auto &pr : pairs) {
        Problem p{{RestrictMode::Zero, 0.0}, pr.first, pr.second};
        check_problem(p, rng, 20000, "zero");
        std::vector<float> e(pr.first.size());
        seen.push_back(restrict_direction(p.cfg, to_float(pr.first).data(),
                                          to_float(pr.second).data(), e.data(), e.size()));
    }
    // Both branches were exercised.
    EXPECT_GT(count_branches(seen, RestrictBranch::Unconstrained), 5);
    EXPECT_GT(count_branches(seen, RestrictBranch::Projected), 5);
}

TEST(RestrictDot, RandomPairsAreOptimal) {
    Rng rng(202);
    const auto pairs = make_pairs(2, 2);
    std::vector<RestrictBranch> seen;
    // delta as a fraction of ||g1|| ||g2||: > 1 is infeasible; also relative to |g2.g1|.
    for (const auto &pr : pairs) {
        const double scale = norm(pr.first) * norm(pr.second);
        for (double f : {0.02, 0.3, 0.7, 0.97, 1.3}) {
            Problem p{{RestrictMode::Dot, f * scale}, pr.first, pr.second};
            check_problem(p, rng, 20000, "dot");
            std::vector<float> e(pr.first.size());
            seen.push_back(restrict_direction(p.cfg, to_float(pr.first).data(),
                                              to_float(pr.second).data(), e.data(), e.size()));
        }
        // A threshold just above g2.g1, so the projection is a small move.
        const double a = dot(pr.first, pr.second);
        Problem p{{RestrictMode::Dot, std::abs(a) * 1.1 + 1e-3 * scale}, pr.first, pr.second};
        check_problem(p, rng, 5000, "dot near g2.g1");
    }
    EXPECT_GT(count_branches(seen, RestrictBranch::Unconstrained), 5);
    EXPECT_GT(count_branches(seen, RestrictBranch::Projected), 5);
    EXPECT_GT(count_branches(seen, RestrictBranch::Fallback), 5);
}

TEST(RestrictDot, NegativeThresholdIsAllowed) {
    // e.g1 >= delta with delta < 0 tolerates a bounded increase of J1: still a convex problem.
    Rng rng(203);
    const auto pairs = make_pairs(3, 1);
    for (const auto &pr : pairs) {
        const double scale = norm(pr.first) * norm(pr.second);
        Problem p{{RestrictMode::Dot, -0.4 * scale}, pr.first, pr.second};
        check_problem(p, rng, 5000, "dot negative");
    }
}

TEST(RestrictCos, RandomPairsAreOptimal) {
    Rng rng(303);
    const auto pairs = make_pairs(4, 2);
    std::vector<RestrictBranch> seen;
    int zero_results = 0;
    for (const auto &pr : pairs) {
        for (double d : {0.0, 0.05, 0.3, 0.7, 0.95}) {
            Problem p{{RestrictMode::Cos, d}, pr.first, pr.second};
            check_problem(p, rng, 20000, "cos");
            std::vector<float> e(pr.first.size());
            seen.push_back(restrict_direction(p.cfg, to_float(pr.first).data(),
                                              to_float(pr.second).data(), e.data(), e.size()));
            if (std::all_of(e.begin(), e.end(), [](float x) { return x == 0.0f; })) ++zero_results;
        }
    }
    EXPECT_GT(count_branches(seen, RestrictBranch::Unconstrained), 5);
    EXPECT_GT(count_branches(seen, RestrictBranch::Projected), 5);
    EXPECT_EQ(count_branches(seen, RestrictBranch::Fallback), 0);
    // The "e.g2 < 0 -> e = 0" case was exercised (near-antiparallel pairs, large delta).
    EXPECT_GT(zero_results, 3);
}

TEST(RestrictZero, HandCases) {
    std::vector<float> e(2);
    const RestrictConfig cfg{RestrictMode::Zero, 0};
    // g1 = (1, 0), g2 = (-1, 1): p = (0, 1), e = sqrt(2) (0, 1).
    {
        const float g1[] = {1, 0}, g2[] = {-1, 1};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_NEAR(e[0], 0.0, 1e-7);
        EXPECT_NEAR(e[1], std::sqrt(2.0), 1e-6);
    }
    // Exactly antiparallel: p = 0, e = 0.
    {
        const float g1[] = {1, 2}, g2[] = {-2, -4};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_EQ(e[0], 0.0f);
        EXPECT_EQ(e[1], 0.0f);
    }
    // g1 = 0: every e satisfies e.g1 >= 0.
    {
        const float g1[] = {0, 0}, g2[] = {-2, 3};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Unconstrained);
        EXPECT_EQ(e[0], -2.0f);
        EXPECT_EQ(e[1], 3.0f);
    }
    // Orthogonal: g2.g1 = 0 is allowed as is.
    {
        const float g1[] = {1, 0}, g2[] = {0, 3};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Unconstrained);
    }
}

TEST(RestrictDot, HandCases) {
    std::vector<float> e(2);
    // g1 = (1, 0), g2 = (-1, 1), delta 0.5: e = (0.5, sqrt(2 - 0.25)).
    {
        const float g1[] = {1, 0}, g2[] = {-1, 1};
        const RestrictConfig cfg{RestrictMode::Dot, 0.5};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_NEAR(e[0], 0.5, 1e-6);
        EXPECT_NEAR(e[1], std::sqrt(1.75), 1e-6);
    }
    // Infeasible: delta 2 > ||g1|| ||g2|| = sqrt(2): e = sqrt(2) (1, 0).
    {
        const float g1[] = {1, 0}, g2[] = {-1, 1};
        const RestrictConfig cfg{RestrictMode::Dot, 2.0};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Fallback);
        EXPECT_NEAR(e[0], std::sqrt(2.0), 1e-6);
        EXPECT_NEAR(e[1], 0.0, 1e-7);
    }
    // Antiparallel: only the first term, e = (delta/||g1||^2) g1.
    {
        const float g1[] = {0, 2}, g2[] = {0, -3};
        const RestrictConfig cfg{RestrictMode::Dot, 1.0};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_NEAR(e[0], 0.0, 1e-7);
        EXPECT_NEAR(e[1], 0.5, 1e-7);
    }
    // g1 = 0 with delta > 0: infeasible, all steps equally safe, e = g2.
    {
        const float g1[] = {0, 0}, g2[] = {1, -1};
        const RestrictConfig cfg{RestrictMode::Dot, 0.1};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Fallback);
        EXPECT_EQ(e[0], 1.0f);
        EXPECT_EQ(e[1], -1.0f);
    }
    // Already good enough.
    {
        const float g1[] = {1, 0}, g2[] = {2, 1};
        const RestrictConfig cfg{RestrictMode::Dot, 1.5};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Unconstrained);
        EXPECT_EQ(e[0], 2.0f);
    }
}

TEST(RestrictCos, HandCases) {
    std::vector<float> e(2);
    // g1 = (1, 0), g2 = (0, 2) (cos 0), delta 0.6: e = 2 (0.6, 0.8).
    {
        const float g1[] = {1, 0}, g2[] = {0, 2};
        const RestrictConfig cfg{RestrictMode::Cos, 0.6};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_NEAR(e[0], 1.2, 1e-6);
        EXPECT_NEAR(e[1], 1.6, 1e-6);
    }
    // g2 at 120 degrees from g1, delta 0.9: the boundary direction u has
    // u.g2 = 0.9 (-0.5) + sqrt(0.19) (0.866) < 0, so e = 0.
    {
        const float g1[] = {1, 0}, g2[] = {-0.5f, 0.8660254f};
        const RestrictConfig cfg{RestrictMode::Cos, 0.9};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_EQ(e[0], 0.0f);
        EXPECT_EQ(e[1], 0.0f);
    }
    // Same g2 with delta 0.3: u.g2 = -0.15 + 0.954 (0.866) > 0, e = (0.3, sqrt(0.91)).
    {
        const float g1[] = {1, 0}, g2[] = {-0.5f, 0.8660254f};
        const RestrictConfig cfg{RestrictMode::Cos, 0.3};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_NEAR(e[0], 0.3, 1e-6);
        EXPECT_NEAR(e[1], std::sqrt(0.91), 1e-6);
    }
    // Antiparallel: e = 0.
    {
        const float g1[] = {1, 1}, g2[] = {-3, -3};
        const RestrictConfig cfg{RestrictMode::Cos, 0.05};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Projected);
        EXPECT_EQ(e[0], 0.0f);
        EXPECT_EQ(e[1], 0.0f);
    }
    // g2 = 0 (the apex) and g1 = 0 (no restriction) pass through.
    {
        const float g1[] = {1, 1}, g2[] = {0, 0};
        const RestrictConfig cfg{RestrictMode::Cos, 0.5};
        EXPECT_EQ(restrict_direction(cfg, g1, g2, e.data(), 2), RestrictBranch::Unconstrained);
        const float h1[] = {0, 0}, h2[] = {1, -2};
        EXPECT_EQ(restrict_direction(cfg, h1, h2, e.data(), 2), RestrictBranch::Unconstrained);
        EXPECT_EQ(e[1], -2.0f);
    }
}

TEST(RestrictCos, RejectsThresholdOutsideRange) {
    const float g1[] = {1, 0}, g2[] = {0, 1};
    float e[2];
    for (double d : {-0.1, 1.0, 1.5, double(NAN)}) {
        try {
            restrict_direction({RestrictMode::Cos, d}, g1, g2, e, 2);
            ADD_FAILURE() << "no error for cos delta " << d;
        } catch (const Error &err) {
            EXPECT_EQ(err.code(), CAC_ERR_INVALID_ARG);
        }
    }
    EXPECT_THROW(restrict_direction({RestrictMode::Dot, INFINITY}, g1, g2, e, 2), Error);
}

// The naive rule: project g2 onto the half-space {e.g1 >= delta}, then clip to ||g2||.
Vec project_then_clip(const Vec &g1, const Vec &g2, double delta) {
    Vec e = g2;
    const double a = dot(g1, g2), n1sq = dot(g1, g1);
    if (a < delta)
        for (size_t i = 0; i < e.size(); ++i) e[i] += (delta - a) / n1sq * g1[i];
    clip_to_ball(e, norm(g2));
    return e;
}

TEST(RestrictDot, ProjectThenClipIsNotTheOptimum) {
    // Hand case: g1 = (1, 0), g2 = (-1, 1), delta 0.5. Naive: (0.5, 1), objective 0.5;
    // closed form: (0.5, sqrt(1.75)), objective -0.5 + 1.3229 = 0.8229.
    const Vec g1 = {1, 0}, g2 = {-1, 1};
    const Vec naive = project_then_clip(g1, g2, 0.5);
    EXPECT_NEAR(naive[0], 0.5, 1e-12);
    EXPECT_NEAR(naive[1], 1.0, 1e-12);
    std::vector<float> e(2);
    restrict_direction({RestrictMode::Dot, 0.5}, to_float(g1).data(), to_float(g2).data(), e.data(),
                       2);
    const Vec ed = to_double(e);
    EXPECT_NEAR(dot(ed, g2), -0.5 + std::sqrt(1.75), 1e-6);
    EXPECT_GT(dot(ed, g2), dot(naive, g2) + 0.3);

    // Over random cases the naive rule is never better when it is feasible, and it is often
    // worse or infeasible (clipping shrinks e.g1 below delta).
    const auto pairs = make_pairs(5, 4);
    int worse = 0, infeasible = 0, total = 0;
    for (const auto &pr : pairs) {
        const double scale = norm(pr.first) * norm(pr.second);
        for (double f : {0.1, 0.5, 0.9}) {
            const double delta = f * scale;
            if (dot(pr.first, pr.second) >= delta) continue;
            ++total;
            const Vec nv = project_then_clip(pr.first, pr.second, delta);
            std::vector<float> ef(pr.first.size());
            restrict_direction({RestrictMode::Dot, delta}, to_float(pr.first).data(),
                               to_float(pr.second).data(), ef.data(), ef.size());
            const Vec cf = to_double(ef);
            const double rr = dot(pr.second, pr.second);
            if (dot(nv, pr.first) < delta - 1e-9 * scale) {
                ++infeasible;
                continue;
            }
            EXPECT_LE(dot(nv, pr.second), dot(cf, pr.second) + 1e-5 * rr);
            if (dot(nv, pr.second) < dot(cf, pr.second) - 1e-3 * rr) ++worse;
        }
    }
    EXPECT_GT(total, 20);
    EXPECT_GT(worse + infeasible, total / 2);
}

TEST(RestrictZero, LargeVectorKeepsConstraint) {
    // 200000 parameters, g2 nearly against g1: the double sums keep e.g1 ~ 0 relative to
    // ||g1|| ||g2|| and ||e|| = ||g2||.
    const size_t n = 200000;
    Rng rng(7);
    std::vector<float> g1(n), g2(n), e(n);
    for (size_t i = 0; i < n; ++i) {
        g1[i] = float(rng.normal() * 1e-3);
        g2[i] = float(-2.0 * g1[i] + 1e-5 * rng.normal());
    }
    EXPECT_EQ(restrict_direction({RestrictMode::Zero, 0}, g1.data(), g2.data(), e.data(), n),
              RestrictBranch::Projected);
    const Vec d1 = to_double(g1), d2 = to_double(g2), de = to_double(e);
    EXPECT_NEAR(dot(de, d1) / (norm(d1) * norm(d2)), 0.0, 1e-6);
    EXPECT_NEAR(norm(de) / norm(d2), 1.0, 1e-5);
    // e is p/||p|| scaled: positively aligned with g2's orthogonal part.
    EXPECT_GT(dot(de, d2), 0.0);
}

}  // namespace
}  // namespace cac
