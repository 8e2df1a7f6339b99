// MLP gradients against central finite differences, for every layer's weights and biases
// and for the input, in double-checked float arithmetic.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/nn/gemm_tiles.h"
#include "core/nn/mlp.h"

namespace cac {
namespace {

// Loss = sum_ij c_ij * out_ij with fixed random c, so dLoss/dOut = c. `pattern` receives
// which hidden units are active: a difference quotient is only valid where a perturbation
// does not move a unit across the ReLU kink, so the test skips those (rare) entries.
double loss_of(const MlpLayout &layout, const std::vector<float> &params,
               const std::vector<float> &x, const std::vector<float> &c, int batch,
               std::vector<bool> *pattern) {
    MlpWorkspace ws(layout, batch);
    std::copy(x.begin(), x.end(), ws.input());
    mlp_forward(layout, params.data(), ws, batch);
    pattern->clear();
    for (int l = 1; l < layout.layers(); ++l)
        for (int i = 0; i < layout.size(l) * batch; ++i) pattern->push_back(ws.act(l)[i] > 0.0f);
    double l = 0;
    for (size_t i = 0; i < c.size(); ++i) l += double(c[i]) * ws.output()[i];
    return l;
}

struct Case {
    std::vector<int> sizes;
    int batch;
};

class MlpGradient : public ::testing::TestWithParam<Case> {};

TEST_P(MlpGradient, MatchesCentralDifferences) {
    const Case tc = GetParam();
    MlpLayout layout(tc.sizes);
    Rng rng(42);
    std::vector<float> params(layout.num_params());
    layout.init(params.data(), rng);
    // Biases away from zero so few units sit at the ReLU kink, where differences lie.
    for (int l = 0; l < layout.layers(); ++l)
        for (int i = 0; i < layout.size(l + 1); ++i) params[layout.bias_offset(l) + i] += 0.1f;
    const int B = tc.batch;
    std::vector<float> x(size_t(layout.inputs()) * B), c(size_t(layout.outputs()) * B);
    for (auto &v : x) v = float(rng.uniform(-1, 1));
    for (auto &v : c) v = float(rng.uniform(-1, 1));

    MlpWorkspace ws(layout, B);
    std::copy(x.begin(), x.end(), ws.input());
    mlp_forward(layout, params.data(), ws, B);
    std::vector<float> grad(layout.num_params(), 123.0f);
    mlp_backward(layout, params.data(), ws, B, c.data(), grad.data(), false, true);
    std::vector<float> gin(ws.input_grad(), ws.input_grad() + x.size());

    const float h = 2e-3f;
    int checked = 0, skipped = 0;
    std::vector<bool> pat_plus, pat_minus;
    // Central difference of the loss in entry i of `v` (a copy of the parameters or of the
    // input), checked against `analytic`; entries whose perturbation crosses a kink are
    // skipped.
    auto check = [&](std::vector<float> v, size_t i, float analytic, bool is_param,
                     const char *what) {
        const float keep = v[i];
        v[i] = keep + h;
        const double lp = is_param ? loss_of(layout, v, x, c, B, &pat_plus)
                                   : loss_of(layout, params, v, c, B, &pat_plus);
        v[i] = keep - h;
        const double lm = is_param ? loss_of(layout, v, x, c, B, &pat_minus)
                                   : loss_of(layout, params, v, c, B, &pat_minus);
        if (pat_plus != pat_minus) {
            ++skipped;
            return;
        }
        const double fd = (lp - lm) / (2.0 * h);
        EXPECT_NEAR(analytic, fd, 2e-3 * (1.0 + std::fabs(fd))) << what << " " << i;
        if (is_param) ++checked;
    };
    // Every parameter of every layer (the shapes are small), then every input.
    for (size_t i = 0; i < params.size(); ++i) check(params, i, grad[i], true, "parameter");
    for (size_t i = 0; i < x.size(); ++i) check(x, i, gin[i], false, "input");
    // Nearly every entry is away from a kink; a test that skipped most would prove nothing.
    EXPECT_LE(skipped, int(params.size() + x.size()) / 8);
    EXPECT_GE(checked, int(params.size()) * 9 / 10);
}

INSTANTIATE_TEST_SUITE_P(Shapes, MlpGradient,
                         ::testing::Values(Case{{3, 5, 2}, 1}, Case{{3, 5, 2}, 4},
                                           Case{{6, 8, 7, 1}, 5}, Case{{5, 4, 4, 4, 3}, 3},
                                           Case{{2, 3}, 2}));

TEST(MlpGradient, AccumulateAddsToExistingGradient) {
    MlpLayout layout({4, 6, 2});
    Rng rng(1);
    std::vector<float> params(layout.num_params());
    layout.init(params.data(), rng);
    MlpWorkspace ws(layout, 3);
    for (int i = 0; i < 12; ++i) ws.input()[i] = float(rng.uniform(-1, 1));
    mlp_forward(layout, params.data(), ws, 3);
    std::vector<float> dout(6, 0.5f), g1(layout.num_params()), g2(layout.num_params(), 1.0f);
    mlp_backward(layout, params.data(), ws, 3, dout.data(), g1.data(), false, false);
    mlp_backward(layout, params.data(), ws, 3, dout.data(), g2.data(), true, false);
    for (size_t i = 0; i < g1.size(); ++i) EXPECT_FLOAT_EQ(g2[i], g1[i] + 1.0f);
}

// Transposed weights handed to the backward pass serve its input gradients as the pass's own
// transposes do: the same gradients (the same bits with the tiled kernel, whose tn product
// multiplies the same transpose), for batches of one and many and an input-row subset.
TEST(MlpGradient, TransposedWeightsGiveTheSameBackwardPass) {
    MlpLayout layout({5, 24, 40, 17, 2});
    Rng rng(9);
    std::vector<float> params(layout.num_params()), params_t(layout.num_params(), 0.0f);
    layout.init(params.data(), rng);
    mlp_transpose_weights(layout, params.data(), params_t.data());
    for (int l = 1; l < layout.layers(); ++l) {  // W_l^T where mlp_backward will look
        const int rows = layout.size(l + 1), cols = layout.size(l);
        for (int i = 0; i < rows; ++i)
            for (int j = 0; j < cols; ++j)
                ASSERT_EQ(params_t[layout.weight_offset(l) + j + size_t(i) * cols],
                          params[layout.weight_offset(l) + i + size_t(j) * rows]);
    }
    for (int B : {1, 9, 64}) {
        MlpWorkspace a(layout, B), b(layout, B);
        for (int i = 0; i < 5 * B; ++i) a.input()[i] = b.input()[i] = float(rng.uniform(-1, 1));
        std::vector<float> dout(size_t(2) * B);
        for (auto &v : dout) v = float(rng.uniform(-1, 1));
        mlp_forward(layout, params.data(), a, B);
        mlp_forward(layout, params.data(), b, B);
        std::vector<float> ga(layout.num_params()), gb(layout.num_params());
        mlp_backward(layout, params.data(), a, B, dout.data(), ga.data(), false, true, 3);
        mlp_backward(layout, params.data(), b, B, dout.data(), gb.data(), false, true, 3,
                     params_t.data());
        const bool same_bits = tiles::available();
        for (size_t i = 0; i < ga.size(); ++i) {
            if (same_bits) {
                ASSERT_EQ(ga[i], gb[i]) << "B " << B << " parameter " << i;
            }
            ASSERT_NEAR(ga[i], gb[i], 1e-5 * (1 + std::fabs(ga[i]))) << "B " << B << " " << i;
        }
        for (int i = 0; i < 2 * B; ++i) {
            if (same_bits) {
                ASSERT_EQ(a.input_grad()[i], b.input_grad()[i]) << "B " << B << " " << i;
            }
            ASSERT_NEAR(a.input_grad()[i], b.input_grad()[i], 1e-5) << "B " << B << " " << i;
        }
    }
}

// A backward pass on kept columns gives each kept sample the input gradient that the full
// pass gives it when the dropped samples' output gradients are zero.
TEST(MlpGradient, KeptColumnsMatchTheFullPassWithZeroedSamples) {
    MlpLayout layout({6, 32, 32, 1});
    Rng rng(5);
    std::vector<float> params(layout.num_params());
    layout.init(params.data(), rng);
    const int B = 40;
    std::vector<float> x(size_t(6) * B), dout(B, 0.0f);
    for (auto &v : x) v = float(rng.uniform(-2, 2));
    std::vector<int> kept;
    for (int j = 0; j < B; ++j)
        if (rng.uniform(0, 1) < 0.5) {
            kept.push_back(j);
            dout[j] = float(rng.uniform(-1, 1));
        }
    ASSERT_GT(kept.size(), 5u);
    ASSERT_LT(kept.size(), size_t(B - 5));
    MlpWorkspace full(layout, B), part(layout, B);
    std::copy(x.begin(), x.end(), full.input());
    std::copy(x.begin(), x.end(), part.input());
    mlp_forward(layout, params.data(), full, B);
    mlp_forward(layout, params.data(), part, B);
    mlp_backward(layout, params.data(), full, B, dout.data(), nullptr, false, true);
    const int n = int(kept.size());
    std::vector<float> dkept(n);
    for (int k = 0; k < n; ++k) dkept[k] = dout[kept[k]];
    mlp_keep_columns(layout, part, kept.data(), n);
    mlp_backward(layout, params.data(), part, n, dkept.data(), nullptr, false, true);
    for (int k = 0; k < n; ++k)
        for (int i = 0; i < 6; ++i) {
            const float want = full.input_grad()[size_t(kept[k]) * 6 + i];
            EXPECT_NEAR(part.input_grad()[size_t(k) * 6 + i], want, 1e-6f * (1 + std::fabs(want)));
        }
    // The last two input rows alone (the critics' action rows), packed 2 x n, at batch n and 1.
    mlp_backward(layout, params.data(), part, n, dkept.data(), nullptr, false, true, 4);
    for (int k = 0; k < n; ++k)
        for (int i = 0; i < 2; ++i) {
            const float want = full.input_grad()[size_t(kept[k]) * 6 + 4 + i];
            EXPECT_NEAR(part.input_grad()[size_t(k) * 2 + i], want, 1e-6f * (1 + std::fabs(want)));
        }
    // The last input row alone (one action: a one-row product), packed 1 x n.
    mlp_backward(layout, params.data(), part, n, dkept.data(), nullptr, false, true, 5);
    for (int k = 0; k < n; ++k) {
        const float want = full.input_grad()[size_t(kept[k]) * 6 + 5];
        EXPECT_NEAR(part.input_grad()[k], want, 1e-6f * (1 + std::fabs(want)));
    }
    const int second = 1;  // part's columns are kept[0], kept[1], ... now
    mlp_keep_columns(layout, part, &second, 1);
    mlp_backward(layout, params.data(), part, 1, dkept.data() + 1, nullptr, false, true, 4);
    for (int i = 0; i < 2; ++i) {
        const float want = full.input_grad()[size_t(kept[1]) * 6 + 4 + i];
        EXPECT_NEAR(part.input_grad()[i], want, 1e-6f * (1 + std::fabs(want)));
    }
    // The same at batch 1.
    mlp_backward(layout, params.data(), part, 1, dkept.data() + 1, nullptr, false, true, 5);
    const float want = full.input_grad()[size_t(kept[1]) * 6 + 5];
    EXPECT_NEAR(part.input_grad()[0], want, 1e-6f * (1 + std::fabs(want)));
}

TEST(MlpForward, ScratchPathMatchesWorkspacePath) {
    // One output (a critic: the queries' dot kernel, its tails at 70 and 83 inputs) and three.
    for (const std::vector<int> &sizes :
         {std::vector<int>{5, 16, 16, 3}, {5, 70, 1}, {18, 256, 83, 1}}) {
        MlpLayout layout(sizes);
        Rng rng(3);
        std::vector<float> params(layout.num_params());
        layout.init(params.data(), rng);
        const int in = layout.inputs(), out_dim = layout.outputs(), width = layout.max_width();
        for (int batch : {1, 7, 13}) {  // 13 = 8 + 4 + 1 columns in the unpacked kernel
            MlpWorkspace ws(layout, batch);
            std::vector<float> x(size_t(in) * batch);
            for (auto &v : x) v = float(rng.uniform(-2, 2));
            std::copy(x.begin(), x.end(), ws.input());
            mlp_forward(layout, params.data(), ws, batch);
            std::vector<float> a(size_t(width) * batch), b(size_t(width) * batch),
                out(size_t(out_dim) * batch);
            mlp_forward_scratch(layout, params.data(), x.data(), batch, a.data(), b.data(),
                                out.data());
            // Matrix-vector and matrix-matrix kernels sum in different orders.
            for (int i = 0; i < out_dim * batch; ++i)
                EXPECT_NEAR(out[i], ws.output()[i], 1e-5f * (1.0f + std::fabs(out[i])))
                    << sizes.size() << " layers, batch " << batch;
        }
    }
}

TEST(MlpForward, MatchesHandComputedNetwork) {
    // 2 -> 2 (ReLU) -> 1 with hand-set weights.
    MlpLayout layout({2, 2, 1});
    std::vector<float> p(layout.num_params());
    // W0 column-major (2x2): [[1, -1], [2, 0.5]] -> entries (0,0)=1 (1,0)=2 (0,1)=-1 (1,1)=0.5
    float *w0 = p.data() + layout.weight_offset(0);
    w0[0] = 1, w0[1] = 2, w0[2] = -1, w0[3] = 0.5f;
    float *b0 = p.data() + layout.bias_offset(0);
    b0[0] = 0.5f, b0[1] = -3;
    float *w1 = p.data() + layout.weight_offset(1);
    w1[0] = 2, w1[1] = -1;
    p[layout.bias_offset(1)] = 0.25f;
    MlpWorkspace ws(layout, 1);
    ws.input()[0] = 1, ws.input()[1] = 2;
    mlp_forward(layout, p.data(), ws, 1);
    // h = relu([1*1 - 1*2 + 0.5, 2*1 + 0.5*2 - 3]) = relu([-0.5, 0]) = [0, 0]; out = 0.25
    EXPECT_FLOAT_EQ(ws.output()[0], 0.25f);
    ws.input()[0] = 3, ws.input()[1] = 1;
    mlp_forward(layout, p.data(), ws, 1);
    // h = relu([3 - 1 + 0.5, 6 + 0.5 - 3]) = [2.5, 3.5]; out = 5 - 3.5 + 0.25 = 1.75
    EXPECT_FLOAT_EQ(ws.output()[0], 1.75f);
}

TEST(MlpLayout, CountsParametersAndInitialisesInBounds) {
    MlpLayout layout({17, 256, 256, 2});
    EXPECT_EQ(layout.num_params(), size_t(17 * 256 + 256 + 256 * 256 + 256 + 256 * 2 + 2));
    std::vector<float> p(layout.num_params());
    Rng rng(5);
    layout.init(p.data(), rng);
    for (int l = 0; l < layout.layers(); ++l) {
        const float bound = 1.0f / std::sqrt(float(layout.size(l)));
        for (size_t i = layout.weight_offset(l); i < layout.bias_offset(l); ++i)
            ASSERT_LE(std::fabs(p[i]), bound);
    }
}

}  // namespace
}  // namespace cac

namespace cac {
namespace {

// Every storage order and the one-wide shapes (k = 1, m = 1) against a plain triple loop.
// C = [C +] op(A) op(B) through GemmContext's nn (op 0), nt (1) or tn (2).
void run_product(GemmContext &ctx, int op, int m, int n, int k, const float *a, int lda,
                 const float *b, int ldb, float *c, int ldc, bool accumulate,
                 const GemmEpilogue &ep) {
    if (op == 0) ctx.nn(m, n, k, a, lda, b, ldb, c, ldc, accumulate, ep);
    if (op == 1) ctx.nt(m, n, k, a, lda, b, ldb, c, ldc, accumulate, ep);
    if (op == 2) ctx.tn(m, n, k, a, lda, b, ldb, c, ldc, accumulate, ep);
}

TEST(Gemm, MatchesNaiveProductForAllOrdersAndShapes) {
    Rng rng(9);
    GemmContext ctx(40, 40, 40);
    const int shapes[][3] = {{1, 7, 5}, {6, 1, 9},    {8, 5, 1},
                             {1, 1, 1}, {33, 17, 29}, {40, 40, 40}};
    for (const auto &sh : shapes) {
        const int m = sh[0], n = sh[1], k = sh[2];
        std::vector<float> a(size_t(m) * k), b(size_t(k) * n);
        for (auto &v : a) v = float(rng.uniform(-1, 1));
        for (auto &v : b) v = float(rng.uniform(-1, 1));
        for (int variant = 0; variant < 3; ++variant) {
            std::vector<float> c(size_t(m) * n, 0.5f), ref(size_t(m) * n, 0.5f);
            for (int i = 0; i < m; ++i)
                for (int j = 0; j < n; ++j) {
                    double acc = 0;
                    for (int p = 0; p < k; ++p) {
                        // nn: A m x k, B k x n; nt: B stored n x k; tn: A stored k x m.
                        const float av = variant == 2 ? a[p + size_t(i) * k] : a[i + size_t(p) * m];
                        const float bv = variant == 1 ? b[j + size_t(p) * n] : b[p + size_t(j) * k];
                        acc += double(av) * bv;
                    }
                    ref[i + size_t(j) * m] += float(acc);
                }
            run_product(ctx, variant, m, n, k, a.data(), variant == 2 ? k : m, b.data(),
                        variant == 1 ? n : k, c.data(), m, true, GemmEpilogue{});
            for (size_t i = 0; i < c.size(); ++i)
                ASSERT_NEAR(c[i], ref[i], 1e-4)
                    << m << "x" << n << "x" << k << " variant " << variant;
        }
    }
}

// Every tile shape of the product (1 to 4 row vectors, a partial last one, 1 to 6 columns),
// the one-wide shapes (k = 1, m = 1 with ldc = 1), tight and padded leading dimensions, with
// and without accumulation, every epilogue (bias, ReLU, gate, ReLU with gate; gates of exactly
// 0 and NaN close like the scalar `g > 0 ? x : 0`), and the tn product too large for the
// context's transpose buffer (Eigen's kernel), against a triple loop in double precision.
TEST(Gemm, EdgesLeadingDimensionsAndEpiloguesMatchNaiveProduct) {
    Rng rng(13);
    GemmContext big(300, 300, 300), small(8, 8, 8);
    const int shapes[][3] = {{64, 256, 64}, {130, 17, 33}, {17, 13, 256},   {256, 7, 18},
                             {5, 11, 64},   {2, 256, 9},   {300, 300, 300}, {64, 9, 1},
                             {1, 40, 7},    {50, 2, 17},   {120, 14, 40},   {57, 8, 64},
                             {3, 64, 256},  {15, 33, 5}};
    for (const auto &sh : shapes)
        for (int pad : {0, 3}) {
            const int m = sh[0], n = sh[1], k = sh[2];
            const int ldc = m + pad, ldg = m + 2 * pad;
            for (int variant = 0; variant < 4; ++variant) {  // nn, nt, tn, tn on `small`
                const bool tn = variant >= 2;
                if (variant == 3 && size_t(m) * k <= 64) continue;  // would fit: not a fallback
                const int a_rows = tn ? k : m, a_cols = tn ? m : k, a_ld = a_rows + pad;
                const int b_rows = variant == 1 ? n : k, b_cols = variant == 1 ? k : n;
                const int b_ld = b_rows + pad;
                std::vector<float> a(size_t(a_ld) * a_cols), b(size_t(b_ld) * b_cols);
                std::vector<float> bias(m), gate(size_t(ldg) * n);
                for (auto &v : a) v = float(rng.uniform(-1, 1));
                for (auto &v : b) v = float(rng.uniform(-1, 1));
                for (auto &v : bias) v = float(rng.uniform(-1, 1));
                for (size_t i = 0; i < gate.size(); ++i)
                    gate[i] = i % 7 == 3
                                  ? 0.0f
                                  : (i % 11 == 5 ? std::nanf("") : float(rng.uniform(-1, 1)));
                // plain + accumulate, bias, bias + ReLU, gate + accumulate, ReLU + gate, gate
                for (int mode = 0; mode < 6; ++mode) {
                    GemmEpilogue ep;
                    if (mode == 1 || mode == 2) ep.bias = bias.data();
                    ep.relu = mode == 2 || mode == 4;
                    if (mode >= 3) {
                        ep.gate = gate.data();
                        ep.ldg = size_t(ldg);
                    }
                    const bool accumulate = mode == 0 || mode == 3;
                    std::vector<float> c(size_t(ldc) * n, 0.75f), ref = c;
                    for (int i = 0; i < m; ++i)
                        for (int j = 0; j < n; ++j) {
                            double acc = accumulate ? 0.75 : (ep.bias ? bias[i] : 0.0);
                            for (int p = 0; p < k; ++p) {
                                const float av =
                                    tn ? a[p + size_t(i) * a_ld] : a[i + size_t(p) * a_ld];
                                const float bv = variant == 1 ? b[j + size_t(p) * b_ld]
                                                              : b[p + size_t(j) * b_ld];
                                acc += double(av) * bv;
                            }
                            if (ep.relu && acc < 0) acc = 0;
                            if (ep.gate && !(gate[i + size_t(j) * ldg] > 0)) acc = 0;
                            ref[i + size_t(j) * ldc] = float(acc);
                        }
                    run_product(variant == 3 ? small : big, tn ? 2 : variant, m, n, k, a.data(),
                                a_ld, b.data(), b_ld, c.data(), ldc, accumulate, ep);
                    // Rows below m of each column (the padding up to ldc) must be untouched.
                    for (size_t i = 0; i < c.size(); ++i)
                        ASSERT_NEAR(c[i], ref[i], 2e-4)
                            << m << "x" << n << "x" << k << " pad " << pad << " variant " << variant
                            << " mode " << mode << " at " << i;
                }
            }
        }
}

// The tiled kernel (AVX-512 builds) sums each element of C in one chain of fused
// multiply-adds over p, from C (accumulating), the bias or zero, as core/nn/gemm.cpp's narrow
// product relies on: checked here against that chain in scalar code for every product order.
// (Shapes with one row or k = 1 take other paths of core/nn/gemm.cpp: not here.)
TEST(Gemm, TiledProductSumsEachElementInOneFusedChain) {
    if (!tiles::available()) GTEST_SKIP() << "this build uses Eigen's product";
    Rng rng(17);
    GemmContext ctx(300, 300, 300);
    const int shapes[][3] = {{64, 256, 64}, {130, 17, 33},   {256, 7, 18}, {5, 11, 64},
                             {3, 64, 256},  {300, 300, 300}, {57, 8, 64},  {16, 9, 2}};
    for (const auto &sh : shapes) {
        const int m = sh[0], n = sh[1], k = sh[2];
        for (int variant = 0; variant < 3; ++variant) {  // nn, nt, tn
            std::vector<float> a(size_t(m) * k), b(size_t(k) * n), bias(m);
            for (auto &v : a) v = float(rng.uniform(-1, 1));
            for (auto &v : b) v = float(rng.uniform(-1, 1));
            for (auto &v : bias) v = float(rng.uniform(-1, 1));
            for (bool accumulate : {false, true}) {
                GemmEpilogue ep;
                if (!accumulate) {
                    ep.bias = bias.data();
                    ep.relu = true;
                }
                std::vector<float> c(size_t(m) * n), want(size_t(m) * n);
                for (auto &v : c) v = float(rng.uniform(-1, 1));
                for (int i = 0; i < m; ++i)
                    for (int j = 0; j < n; ++j) {
                        float acc = accumulate ? c[i + size_t(j) * m] : bias[i];
                        for (int p = 0; p < k; ++p) {
                            const float av =
                                variant == 2 ? a[p + size_t(i) * k] : a[i + size_t(p) * m];
                            const float bv =
                                variant == 1 ? b[j + size_t(p) * n] : b[p + size_t(j) * k];
                            acc = std::fma(av, bv, acc);
                        }
                        want[i + size_t(j) * m] = ep.relu && !(acc > 0) ? 0.0f : acc;
                    }
                run_product(ctx, variant, m, n, k, a.data(), variant == 2 ? k : m, b.data(),
                            variant == 1 ? n : k, c.data(), m, accumulate, ep);
                for (size_t i = 0; i < c.size(); ++i)
                    ASSERT_EQ(c[i], want[i]) << m << "x" << n << "x" << k << " variant " << variant
                                             << " accumulate " << accumulate << " at " << i;
            }
        }
    }
}

// Every row-block path of the matrix-vector kernels (256, 128, 64, 32 and 16 rows, the last rows),
// with a leading dimension larger than the rows, overwriting and accumulating.
TEST(Gemm, DotMatchesNaiveSum) {
    Rng rng(12);
    for (int k : {0, 1, 15, 16, 17, 63, 64, 65, 80, 256, 300}) {
        std::vector<float> a(k), x(k);
        for (auto &v : a) v = float(rng.uniform(-1, 1));
        for (auto &v : x) v = float(rng.uniform(-1, 1));
        float y = 0.75f;
        dot_accumulate(k, a.data(), x.data(), &y);
        double ref = 0.75;
        for (int p = 0; p < k; ++p) ref += double(a[p]) * x[p];
        EXPECT_NEAR(y, ref, 1e-5) << "k " << k;
    }
}

TEST(Gemm, MatrixVectorMatchesNaiveProduct) {
    Rng rng(11);
    for (int m : {1, 5, 16, 17, 32, 64, 130, 256, 300, 529}) {
        for (int k : {1, 3, 7, 18, 256}) {
            const int lda = m + 3;
            std::vector<float> a(size_t(lda) * k), x(k), xt(m);
            for (auto &v : a) v = float(rng.uniform(-1, 1));
            for (auto &v : x) v = float(rng.uniform(-1, 1));
            for (auto &v : xt) v = float(rng.uniform(-1, 1));
            for (bool accumulate : {false, true}) {
                std::vector<float> y(m, 0.25f), yt(k, -0.5f);
                gemv_n(m, k, a.data(), lda, x.data(), y.data(), accumulate);
                gemv_t(m, k, a.data(), lda, xt.data(), yt.data(), accumulate);
                for (int i = 0; i < m; ++i) {
                    double ref = accumulate ? 0.25 : 0.0;
                    for (int p = 0; p < k; ++p) ref += double(a[i + size_t(p) * lda]) * x[p];
                    ASSERT_NEAR(y[i], ref, 1e-4) << m << "x" << k << " row " << i;
                }
                for (int p = 0; p < k; ++p) {
                    double ref = accumulate ? -0.5 : 0.0;
                    for (int i = 0; i < m; ++i) ref += double(a[i + size_t(p) * lda]) * xt[i];
                    ASSERT_NEAR(yt[p], ref, 1e-4) << m << "x" << k << " column " << p;
                }
            }
        }
    }
}

// gemv_n sums each row in the order core/nn/gemm.cpp documents, whatever the build's vector
// width: rows in spans of 256 or 128 keep one sum over the columns, spans of 64, 32 and 16
// split it into 2, 4 and 8 interleaved sums added in order. Reproduced here in scalar code to
// the bit: fused steps on builds with FMA, a product then a sum without (the rows past the
// last multiple of 16 go through Eigen: not checked).
float multiply_add(float a, float x, float s) {
#if defined(__FMA__)
    return std::fma(a, x, s);
#else
    return s + a * x;  // no FMA instruction to contract this into
#endif
}

TEST(Gemm, MatrixVectorSumsEachRowInTheDocumentedOrder) {
    Rng rng(13);
    for (int m : {16, 48, 64, 112, 128, 256, 400, 529}) {
        for (int k : {1, 3, 7, 18, 256}) {
            const int lda = m + 5;
            std::vector<float> a(size_t(lda) * k), x(k), y(m);
            for (auto &v : a) v = float(rng.uniform(-1, 1));
            for (auto &v : x) v = float(rng.uniform(-1, 1));
            for (auto &v : y) v = float(rng.uniform(-1, 1));
            std::vector<float> got = y;
            gemv_n(m, k, a.data(), lda, x.data(), got.data(), true);
            int i = 0;
            for (int span : {256, 128, 64, 32, 16}) {
                const int ku = span >= 128 ? 1 : 128 / span;
                for (; i + span <= m; i += span)
                    for (int r = i; r < i + span; ++r) {
                        float sums[8] = {y[r]};
                        int p = 0;
                        for (; p + ku <= k; p += ku)
                            for (int u = 0; u < ku; ++u)
                                sums[u] =
                                    multiply_add(a[r + size_t(p + u) * lda], x[p + u], sums[u]);
                        for (; p < k; ++p)
                            sums[0] = multiply_add(a[r + size_t(p) * lda], x[p], sums[0]);
                        float want = sums[0];
                        for (int u = 1; u < ku; ++u) want += sums[u];
                        ASSERT_EQ(got[r], want) << m << "x" << k << " row " << r;
                    }
            }
        }
    }
}

}  // namespace
}  // namespace cac
