// Planar geometry written from scratch for tests/unit/sim/test_auv_*.cpp, the reference the
// auv_pool range finder, contact test and clearances are checked against. It computes each
// answer another way than sim/auv_world does (rays against every rectangle edge instead of
// the slab method, edge crossings plus vertex containment instead of FCL's contact, point to
// segment distances instead of GJK), so agreement is evidence, not a copy of the code.
#ifndef CAC_TESTS_UNIT_AUV_GEOMETRY_REFERENCE_H
#define CAC_TESTS_UNIT_AUV_GEOMETRY_REFERENCE_H

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "sim/auv_world.h"

namespace cac {
namespace sim {
namespace reference {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kDeg = kPi / 180.0;

struct V2 {
    double x, y;
};
inline V2 operator-(V2 a, V2 b) {
    return {a.x - b.x, a.y - b.y};
}
inline V2 operator+(V2 a, V2 b) {
    return {a.x + b.x, a.y + b.y};
}
inline V2 operator*(double k, V2 a) {
    return {k * a.x, k * a.y};
}
inline double dot(V2 a, V2 b) {
    return a.x * b.x + a.y * b.y;
}
// a b - c d by Kahan's algorithm: within an ulp or two, and exactly 0 when the two products
// are equal. The plain a.x * b.y - a.y * b.x is contracted into an FMA by GCC for C++ with
// -march=native, which gives the product's rounding error (2^-54) instead of 0 for the ray
// (k, k) through the corner (1.5, 1.5): exact touching cases would then depend on flags.
inline double diff_of_products(double a, double b, double c, double d) {
    const double w = c * d;
    const double e = std::fma(-c, d, w);  // w - c d, exactly
    const double f = std::fma(a, b, -w);  // a b - w, rounded once
    return f + e;
}
inline double cross(V2 a, V2 b) {
    return diff_of_products(a.x, b.y, a.y, b.x);
}

using Poly = std::array<V2, 4>;

// The rectangle's corners, counter-clockwise, from its centre, sides and yaw.
inline Poly corners(double cx, double cy, double length, double width, double yaw) {
    const double c = std::cos(yaw), s = std::sin(yaw), a = 0.5 * length, b = 0.5 * width;
    const double lx[4] = {-a, a, a, -a}, ly[4] = {-b, -b, b, b};
    Poly p;
    for (int i = 0; i < 4; ++i) p[i] = {cx + c * lx[i] - s * ly[i], cy + s * lx[i] + c * ly[i]};
    return p;
}
inline Poly corners(const Box2 &b) {
    return corners(b.x, b.y, b.length, b.width, b.yaw);
}

// Closed containment (the boundary counts) in a counter-clockwise convex polygon.
inline bool inside(const Poly &p, V2 q) {
    for (int i = 0; i < 4; ++i)
        if (cross(p[(i + 1) % 4] - p[i], q - p[i]) < 0) return false;
    return true;
}

// First t >= 0 with o + t u on the closed segment [a, b], or +inf. Touching an endpoint is
// a hit; a ray along the segment's line hits the segment's nearest point.
inline double ray_segment(V2 o, V2 u, V2 a, V2 b) {
    const V2 e = b - a, w = a - o;
    const double den = cross(u, e);
    if (den == 0.0) {
        if (cross(w, u) != 0.0) return kInf;  // parallel, not collinear
        const double t0 = dot(w, u), t1 = dot(b - o, u);
        if (std::max(t0, t1) < 0) return kInf;
        return std::max(0.0, std::min(t0, t1));
    }
    const double t = cross(w, e) / den, s = cross(w, u) / den;
    if (t < 0 || s < 0 || s > 1) return kInf;
    return t;
}

inline double ray_polygon(const Poly &p, V2 o, V2 u) {
    if (inside(p, o)) return 0.0;
    double best = kInf;
    for (int i = 0; i < 4; ++i) best = std::min(best, ray_segment(o, u, p[i], p[(i + 1) % 4]));
    return best;
}

// The walls as the lines x = +-h, y = +-h seen from inside the pool.
inline double ray_walls(double h, V2 o, V2 u) {
    double best = kInf;
    if (u.x > 0) best = std::min(best, (h - o.x) / u.x);
    if (u.x < 0) best = std::min(best, (-h - o.x) / u.x);
    if (u.y > 0) best = std::min(best, (h - o.y) / u.y);
    if (u.y < 0) best = std::min(best, (-h - o.y) / u.y);
    return best;
}

inline double ref_range(const std::vector<Box2> &obstacles, double h, V2 o, double angle,
                        double max_range) {
    const V2 u{std::cos(angle), std::sin(angle)};
    double best = ray_walls(h, o, u);
    for (const Box2 &b : obstacles) best = std::min(best, ray_polygon(corners(b), o, u));
    return std::min(best, max_range);
}

inline double point_segment(V2 q, V2 a, V2 b) {
    const V2 e = b - a;
    const double t = std::clamp(dot(q - a, e) / dot(e, e), 0.0, 1.0);
    const V2 d = q - (a + t * e);
    return std::sqrt(dot(d, d));
}

inline double point_polygon(const Poly &p, V2 q) {
    if (inside(p, q)) return 0.0;
    double best = kInf;
    for (int i = 0; i < 4; ++i) best = std::min(best, point_segment(q, p[i], p[(i + 1) % 4]));
    return best;
}

inline int orient(V2 a, V2 b, V2 c) {
    const double v = cross(b - a, c - a);
    return (v > 0) - (v < 0);
}
inline bool on_segment(V2 a, V2 b, V2 q) {
    return std::min(a.x, b.x) <= q.x && q.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= q.y &&
           q.y <= std::max(a.y, b.y);
}
// Closed segments [a, b] and [c, d] share a point.
inline bool segments_meet(V2 a, V2 b, V2 c, V2 d) {
    const int o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a),
              o4 = orient(c, d, b);
    if (o1 != o2 && o3 != o4) return true;
    return (o1 == 0 && on_segment(a, b, c)) || (o2 == 0 && on_segment(a, b, d)) ||
           (o3 == 0 && on_segment(c, d, a)) || (o4 == 0 && on_segment(c, d, b));
}

// Two convex rectangles overlap iff an edge of one meets an edge of the other or one holds
// a vertex of the other.
inline bool overlap(const Poly &p, const Poly &q) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (segments_meet(p[i], p[(i + 1) % 4], q[j], q[(j + 1) % 4])) return true;
    return inside(p, q[0]) || inside(q, p[0]);
}

// Distance between disjoint convex polygons: the closest pair always involves a vertex.
inline double polygon_distance(const Poly &p, const Poly &q) {
    double best = kInf;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            best = std::min(best, point_segment(p[i], q[j], q[(j + 1) % 4]));
            best = std::min(best, point_segment(q[j], p[i], p[(i + 1) % 4]));
        }
    return best;
}

// Penetration depth of overlapping rectangles by the separating axes (the 4 edge normals):
// the smallest projection overlap. Used only to skip poses too close to touching.
inline double penetration(const Poly &p, const Poly &q) {
    double depth = kInf;
    for (const Poly *r : {&p, &q})
        for (int i = 0; i < 2; ++i) {
            const V2 e = (*r)[i + 1] - (*r)[i];
            const V2 n = (1.0 / std::sqrt(dot(e, e))) * V2{-e.y, e.x};
            double pmin = kInf, pmax = -kInf, qmin = kInf, qmax = -kInf;
            for (int k = 0; k < 4; ++k) {
                pmin = std::min(pmin, dot(n, p[k]));
                pmax = std::max(pmax, dot(n, p[k]));
                qmin = std::min(qmin, dot(n, q[k]));
                qmax = std::max(qmax, dot(n, q[k]));
            }
            depth = std::min(depth, std::min(pmax, qmax) - std::max(pmin, qmin));
        }
    return depth;
}

// Signed amount by which the polygon pokes out of the pool (> 0: into a wall), and the
// polygon's distance to the walls when it is inside (the nearest point is a vertex).
inline double wall_excess(const Poly &p, double h) {
    double m = -kInf;
    for (const V2 &v : p) m = std::max(m, std::max(std::abs(v.x), std::abs(v.y)) - h);
    return m;
}

inline double wrap(double a) {
    a = std::fmod(a + kPi, 2 * kPi);
    if (a < 0) a += 2 * kPi;
    return a - kPi;
}

}  // namespace reference
}  // namespace sim
}  // namespace cac

#endif
