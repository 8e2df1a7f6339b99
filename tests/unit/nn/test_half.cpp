// Half storage (core/nn/half.h): the conversion against a brute-force search for the nearest
// half, every half through a round trip, the vector conversion against the scalar one, and
// the half-weight dense layer against a double-precision sum over the same weights.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/common/rng.h"
#include "core/nn/half.h"

// The same source compiled for x86-64-v3 (AVX2, F16C, FMA) and for the x86-64 baseline (no
// F16C: the scalar code), each in a namespace of its own (tests/CMakeLists.txt), so that every
// path is checked here whatever this build's own -march.
#define CAC_HALF_DECLARE(ns)                                                       \
    namespace ns {                                                                 \
    void floats_to_half(const float *in, size_t n, uint16_t *out);                 \
    void dense_forward_half(const uint16_t *w, const float *b, int rows, int cols, \
                            const float *in, int batch, float *out, bool relu);    \
    }
CAC_HALF_DECLARE(cac_half_v3)
CAC_HALF_DECLARE(cac_half_base)

namespace cac {
namespace {

struct HalfPath {
    const char *name;
    void (*convert)(const float *, size_t, uint16_t *);
    void (*dense)(const uint16_t *, const float *, int, int, const float *, int, float *, bool);
    bool runs_here;
};

const HalfPath kPaths[] = {
    {"this build", floats_to_half, dense_forward_half, true},
    {"x86-64-v3", cac_half_v3::floats_to_half, cac_half_v3::dense_forward_half,
     __builtin_cpu_supports("avx2") && __builtin_cpu_supports("f16c") &&
         __builtin_cpu_supports("fma")},
    {"x86-64 (scalar)", cac_half_base::floats_to_half, cac_half_base::dense_forward_half, true},
};

bool is_nan_half(uint16_t h) {
    return (h & 0x7c00u) == 0x7c00u && (h & 0x3ffu) != 0;
}

TEST(HalfConversion, KnownValues) {
    EXPECT_EQ(float_to_half(0.0f), 0x0000);
    EXPECT_EQ(float_to_half(-0.0f), 0x8000);
    EXPECT_EQ(float_to_half(1.0f), 0x3c00);
    EXPECT_EQ(float_to_half(-2.0f), 0xc000);
    EXPECT_EQ(float_to_half(65504.0f), 0x7bff);                      // largest half
    EXPECT_EQ(float_to_half(65519.996f), 0x7bff);                    // just below the tie
    EXPECT_EQ(float_to_half(65520.0f), 0x7c00);                      // tie, rounds to infinity
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -14)), 0x0400);         // smallest normal
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -24)), 0x0001);         // smallest subnormal
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -25)), 0x0000);         // tie to even: zero
    EXPECT_EQ(float_to_half(std::ldexp(3.0f, -26)), 0x0001);         // 0.75 units: one
    EXPECT_EQ(float_to_half(std::ldexp(3.0f, -25)), 0x0002);         // 1.5 units, tie: two
    EXPECT_EQ(float_to_half(1.0f + std::ldexp(1.0f, -11)), 0x3c00);  // tie, even below
    EXPECT_EQ(float_to_half(1.0f + std::ldexp(3.0f, -11)), 0x3c02);  // tie, even above
    EXPECT_EQ(float_to_half(INFINITY), 0x7c00);
    EXPECT_EQ(float_to_half(-INFINITY), 0xfc00);
    EXPECT_TRUE(is_nan_half(float_to_half(NAN)));
    EXPECT_EQ(half_to_float(0x3555), 0.333251953125f);
    EXPECT_EQ(half_to_float(0x0001), std::ldexp(1.0f, -24));
    EXPECT_EQ(half_to_float(0xfbff), -65504.0f);
    EXPECT_TRUE(std::isnan(half_to_float(0x7e00)));
}

TEST(HalfConversion, EveryHalfRoundTrips) {
    for (uint32_t h = 0; h < 0x10000u; ++h) {
        if (is_nan_half(uint16_t(h))) continue;
        ASSERT_EQ(float_to_half(half_to_float(uint16_t(h))), h) << std::hex << h;
    }
}

// The nearest finite half of x's sign by search, ties to the even encoding.
uint16_t nearest_half_by_search(float x) {
    const uint32_t sign = std::signbit(x) ? 0x8000u : 0u;
    uint16_t best = 0;
    double best_d = INFINITY;
    for (uint32_t m = 0; m <= 0x7bffu; ++m) {
        const double d = std::fabs(double(x) - double(half_to_float(uint16_t(sign | m))));
        if (d < best_d || (d == best_d && (m & 1u) == 0)) best = uint16_t(sign | m), best_d = d;
    }
    return best;
}

float random_float_of_any_scale(Rng &rng) {
    // Magnitudes from 2^-28 (below the subnormals) to 2^16 (past the largest half).
    const float mag = float(std::ldexp(rng.uniform(1.0, 2.0), int(rng.uniform(-28, 16))));
    return rng.uniform() < 0.5 ? -mag : mag;
}

TEST(HalfConversion, RoundsToTheNearestHalfFoundBySearch) {
    Rng rng(3);
    for (int i = 0; i < 300; ++i) {
        const float x = random_float_of_any_scale(rng);
        if (std::fabs(x) >= 65520.0f) {
            EXPECT_EQ(float_to_half(x), x > 0 ? 0x7c00 : 0xfc00) << x;
            continue;
        }
        EXPECT_EQ(float_to_half(x), nearest_half_by_search(x)) << x;
    }
}

// fits_half accepts exactly the finite values up to the largest half, each of which
// converts to a finite half; one value outside the range fails a whole array.
TEST(HalfConversion, FitsHalfIsTheFiniteRange) {
    Rng rng(9);
    for (int i = 0; i < 100000; ++i) {
        const float x = random_float_of_any_scale(rng);
        const bool fits = std::fabs(x) <= 65504.0f;
        ASSERT_EQ(fits_half(&x, 1), fits) << x;
        if (fits) {
            ASSERT_NE(float_to_half(x) & 0x7c00, 0x7c00) << x;
        }
    }
    std::vector<float> x(37, 65504.0f);
    EXPECT_TRUE(fits_half(x.data(), x.size()));
    for (float bad : {65504.01f, -1e6f, INFINITY, -INFINITY, NAN}) {
        x[30] = bad;
        EXPECT_FALSE(fits_half(x.data(), x.size())) << bad;
        EXPECT_TRUE(fits_half(x.data(), 30));
    }
}

TEST(HalfConversion, VectorConversionMatchesScalar) {
    Rng rng(4);
    std::vector<float> x(1003);  // not a multiple of 8 or 16: the tail too
    for (auto &v : x) v = random_float_of_any_scale(rng);
    x[5] = INFINITY, x[6] = -0.0f, x[7] = 65520.0f;
    for (const HalfPath &p : kPaths) {
        if (!p.runs_here) continue;
        std::vector<uint16_t> h(x.size());
        p.convert(x.data(), x.size(), h.data());
        for (size_t i = 0; i < x.size(); ++i)
            ASSERT_EQ(h[i], float_to_half(x[i])) << p.name << ": " << i << " " << x[i];
    }
}

struct Layer {
    int rows, cols;
    std::vector<uint16_t> w;
    std::vector<float> b;
};

Layer random_layer(int rows, int cols, Rng &rng) {
    Layer l{rows, cols, {}, {}};
    std::vector<float> w(size_t(rows) * cols);
    for (auto &v : w) v = float(rng.uniform(-0.3, 0.3));
    l.w.resize(w.size());
    floats_to_half(w.data(), w.size(), l.w.data());
    for (int i = 0; i < rows; ++i) l.b.push_back(float(rng.uniform(-0.5, 0.5)));
    return l;
}

void matches_a_double_sum(const HalfPath &p) {
    Rng rng(5);
    for (int rows : {1, 7, 16, 37, 256})
        for (int cols : {1, 18, 256})
            for (int batch : {1, 3, 4, 9}) {
                const Layer l = random_layer(rows, cols, rng);
                std::vector<float> in(size_t(cols) * batch), out(size_t(rows) * batch, NAN);
                for (auto &v : in) v = float(rng.uniform(-2, 2));
                for (bool relu : {false, true}) {
                    p.dense(l.w.data(), l.b.data(), rows, cols, in.data(), batch, out.data(), relu);
                    for (int c = 0; c < batch; ++c)
                        for (int i = 0; i < rows; ++i) {
                            double sum = l.b[i], scale = std::fabs(l.b[i]);
                            for (int j = 0; j < cols; ++j) {
                                const double t = double(half_to_float(l.w[size_t(j) * rows + i])) *
                                                 in[size_t(c) * cols + j];
                                sum += t, scale += std::fabs(t);
                            }
                            if (relu) sum = std::max(sum, 0.0);
                            ASSERT_NEAR(out[size_t(c) * rows + i], sum, 1e-6 * (1 + scale))
                                << p.name << ": " << rows << "x" << cols << " batch " << batch
                                << " row " << i;
                        }
                }
            }
}

TEST(DenseForwardHalf, MatchesADoubleSumOverTheSameWeights) {
    for (const HalfPath &p : kPaths) {
        if (p.runs_here) matches_a_double_sum(p);
    }
}

TEST(DenseForwardHalf, ARowsAnswerDoesNotDependOnTheBatch) {
    Rng rng(6);
    const int rows = 203, cols = 70, batch = 11;  // 203: the v3 path's row tail too
    const Layer l = random_layer(rows, cols, rng);
    std::vector<float> in(size_t(cols) * batch), out(size_t(rows) * batch), one(rows);
    for (auto &v : in) v = float(rng.uniform(-2, 2));
    for (const HalfPath &p : kPaths) {
        if (!p.runs_here) continue;
        p.dense(l.w.data(), l.b.data(), rows, cols, in.data(), batch, out.data(), true);
        for (int c = 0; c < batch; ++c) {
            p.dense(l.w.data(), l.b.data(), rows, cols, &in[size_t(c) * cols], 1, one.data(), true);
            ASSERT_EQ(0, std::memcmp(one.data(), &out[size_t(c) * rows], sizeof(float) * rows))
                << p.name << ": column " << c;
        }
    }
}

// The vector paths make the same fused steps in the same order, so an AVX-512 build's answers
// are the v3 path's to the bit. (On a v3 build both sides would be the same code.)
TEST(DenseForwardHalf, VectorPathsAgreeToTheBit) {
#if defined(__AVX512F__)
    if (!kPaths[1].runs_here) GTEST_SKIP() << "no AVX2/F16C/FMA here";
    Rng rng(7);
    for (int batch : {1, 4, 6}) {
        const int rows = 259, cols = 256;
        const Layer l = random_layer(rows, cols, rng);
        std::vector<float> in(size_t(cols) * batch), a(size_t(rows) * batch), b(a.size());
        for (auto &v : in) v = float(rng.uniform(-2, 2));
        dense_forward_half(l.w.data(), l.b.data(), rows, cols, in.data(), batch, a.data(), true);
        cac_half_v3::dense_forward_half(l.w.data(), l.b.data(), rows, cols, in.data(), batch,
                                        b.data(), true);
        ASSERT_EQ(0, std::memcmp(a.data(), b.data(), sizeof(float) * a.size())) << batch;
    }
#else
    GTEST_SKIP() << "this build has no AVX-512 path to compare";
#endif
}

}  // namespace
}  // namespace cac
