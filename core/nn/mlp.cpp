#include "core/nn/mlp.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>

#include "core/common/copy.h"
#include "core/nn/gemm_tiles.h"
#include "core/nn/half.h"

namespace cac {

MlpLayout::MlpLayout(std::vector<int> sizes) : sizes_(std::move(sizes)) {
    for (int l = 0; l < layers(); ++l) {
        w_off_.push_back(num_params_);
        num_params_ += size_t(sizes_[l]) * sizes_[l + 1];
        b_off_.push_back(num_params_);
        num_params_ += size_t(sizes_[l + 1]);
    }
    max_width_ = *std::max_element(sizes_.begin(), sizes_.end());
}

void MlpLayout::init(float *params, Rng &rng) const {
    for (int l = 0; l < layers(); ++l) {
        const double bound = 1.0 / std::sqrt(double(sizes_[l]));
        float *w = params + w_off_[l];
        const size_t nw = size_t(sizes_[l]) * sizes_[l + 1];
        for (size_t i = 0; i < nw; ++i) w[i] = float(rng.uniform(-bound, bound));
        float *b = params + b_off_[l];
        for (int i = 0; i < sizes_[l + 1]; ++i) b[i] = float(rng.uniform(-bound, bound));
    }
}

MlpWorkspace::MlpWorkspace(const MlpLayout &layout, int max_batch)
    : max_batch_(max_batch),
      gemm_(layout.max_width(), std::max(layout.max_width(), max_batch),
            std::max(layout.max_width(), max_batch)) {
    for (int i = 0; i <= layout.layers(); ++i) {
        acts_.emplace_back(size_t(layout.size(i)) * max_batch, 0.0f);
        deltas_.emplace_back(size_t(layout.size(i)) * max_batch, 0.0f);
    }
}

namespace {

// out (rows x batch) = W (rows x cols) * in (cols x batch) + b, then ReLU unless last.
// Without a GEMM context (the reentrant queries) the product needs no packing buffers.
void dense_forward(GemmContext *gemm, const float *w, const float *b, int rows, int cols,
                   const float *in, int batch, float *out, bool relu) {
    if (gemm && batch > 1) {  // the bias and the ReLU ride along with the product's stores
        GemmEpilogue ep;
        ep.bias = b;
        ep.relu = relu;
        gemm->nn(rows, batch, cols, w, rows, in, cols, out, rows, false, ep);
        return;
    }
    // A loop, not one memcpy per sample: at a width of 64 the calls cost more than the copy.
    for (int j = 0; j < batch; ++j) {
        float *col = out + size_t(j) * rows;
        for (int i = 0; i < rows; ++i) col[i] = b[i];
    }
    if (!gemm && rows == 1)  // a query's one-row output layer: one vector dot per sample
        for (int j = 0; j < batch; ++j) dot_accumulate(cols, w, in + size_t(j) * cols, out + j);
    else if (batch == 1)
        gemv_n(rows, cols, w, rows, in, out, true);
    else
        gemm_few(rows, batch, cols, w, rows, in, cols, out, rows);
    GemmEpilogue ep;
    ep.relu = relu;
    apply_epilogue(rows, batch, out, rows, ep);
}

// gb[0 .. r) [+]= the sum of dz's columns over rows [0, r) (leading dimension ld), with the
// running sums in a local array: summed into gb itself, every column would store and reload
// them (the compiler cannot rule out that gb and dz overlap). R > 0 fixes r at compile time,
// so that the sums stay in registers.
template <int R>
void bias_block(int r, int batch, const float *dz, size_t ld, float *gb, bool accumulate) {
    constexpr int kMax = R > 0 ? R : 64;
    if (R > 0) r = R;
    float sum[kMax];
    for (int i = 0; i < r; ++i) sum[i] = accumulate ? gb[i] : 0.0f;
    for (int j = 0; j < batch; ++j) {
        const float *col = dz + size_t(j) * ld;
        for (int i = 0; i < r; ++i) sum[i] += col[i];
    }
    for (int i = 0; i < r; ++i) gb[i] = sum[i];
}

// gb (rows) [+]= the sum of dz's columns, in blocks of 64 rows. Every block adds the columns
// in the same order, so the bits do not depend on the blocking.
void bias_gradient(int rows, int batch, const float *dz, float *gb, bool accumulate) {
    constexpr int kBlock = 64;
    for (int i0 = 0; i0 < rows; i0 += kBlock) {
        const int r = std::min(kBlock, rows - i0);
        if (r == kBlock)
            bias_block<kBlock>(r, batch, dz + i0, size_t(rows), gb + i0, accumulate);
        else
            bias_block<0>(r, batch, dz + i0, size_t(rows), gb + i0, accumulate);
    }
}

}  // namespace

void mlp_forward(const MlpLayout &layout, const float *params, MlpWorkspace &ws, int batch) {
    const int L = layout.layers();
    for (int l = 0; l < L; ++l)
        dense_forward(&ws.gemm(), params + layout.weight_offset(l), params + layout.bias_offset(l),
                      layout.size(l + 1), layout.size(l), ws.act(l), batch, ws.act(l + 1),
                      l + 1 < L);
}

void mlp_backward(const MlpLayout &layout, const float *params, MlpWorkspace &ws, int batch,
                  const float *dout, float *grad, bool accumulate, bool want_input_grad,
                  int input_grad_first, const float *params_t) {
    assert(input_grad_first >= 0 && input_grad_first <= layout.inputs());
    const int L = layout.layers();
    // The output layer is linear: its pre-activation delta is dout itself.
    std::memcpy(ws.delta(L), dout, sizeof(float) * size_t(layout.outputs()) * batch);
    for (int l = L - 1; l >= 0; --l) {
        const int rows = layout.size(l + 1), cols = layout.size(l);
        const float *dz = ws.delta(l + 1);
        if (grad) {
            // dW = dZ * X^T, db = sum of dZ's columns.
            float *gw = grad + layout.weight_offset(l);
            ws.gemm().nt(rows, cols, batch, dz, rows, ws.act(l), cols, gw, rows, accumulate);
            bias_gradient(rows, batch, dz, grad + layout.bias_offset(l), accumulate);
        }
        if (l == 0 && !want_input_grad) break;
        if (l == 0) {  // the input's rows from input_grad_first on: W's columns from there on
            const int r0 = input_grad_first, m = cols - input_grad_first;
            const float *w = params + layout.weight_offset(0) + size_t(r0) * rows;
            if (batch > 1)
                ws.gemm().tn(m, batch, rows, w, rows, dz, rows, ws.delta(0), m, false);
            else
                gemv_t(rows, m, w, rows, dz, ws.delta(0), false);
            break;
        }
        // dX = W^T dZ, then through the ReLU of activation l.
        float *dx = ws.delta(l);
        const float *w = params + layout.weight_offset(l);
        if (batch > 1) {  // the ReLU's derivative rides along with the product's stores
            GemmEpilogue ep;
            ep.gate = ws.act(l);
            ep.ldg = size_t(cols);
            if (params_t)  // the product tn would run on its own transpose: the same bits
                ws.gemm().nn(cols, batch, rows, params_t + layout.weight_offset(l), cols, dz, rows,
                             dx, cols, false, ep);
            else
                ws.gemm().tn(cols, batch, rows, w, rows, dz, rows, dx, cols, false, ep);
            continue;
        }
        gemv_t(rows, cols, w, rows, dz, dx, false);
        GemmEpilogue ep;
        ep.gate = ws.act(l);
        apply_epilogue(cols, 1, dx, cols, ep);
    }
}

void mlp_transpose_weights(const MlpLayout &layout, const float *params, float *params_t) {
    for (int l = 1; l < layout.layers(); ++l) {
        const int rows = layout.size(l + 1), cols = layout.size(l);
        const float *w = params + layout.weight_offset(l);
        float *t = params_t + layout.weight_offset(l);
        if (tiles::available()) {
            tiles::transpose(rows, cols, w, size_t(rows), t, size_t(cols));
            continue;
        }
        for (int i = 0; i < rows; ++i)
            for (int j = 0; j < cols; ++j) t[j + size_t(i) * cols] = w[i + size_t(j) * rows];
    }
}

void mlp_keep_columns(const MlpLayout &layout, MlpWorkspace &ws, const int *idx, int n) {
    for (int i = 0; i <= layout.layers(); ++i) {
        const size_t rows = size_t(layout.size(i));
        float *a = ws.act(i);
        // idx is increasing, so idx[k] >= k: each copy reads a column not yet overwritten.
        for (int k = 0; k < n; ++k)
            if (idx[k] != k) copy_floats(a + k * rows, a + size_t(idx[k]) * rows, rows);
    }
}

void mlp_forward_scratch(const MlpLayout &layout, const float *params, const float *in, int batch,
                         float *scratch_a, float *scratch_b, float *out, const uint16_t *half) {
    const int L = layout.layers();
    const float *x = in;
    for (int l = 0; l < L; ++l) {
        float *y = (l + 1 == L) ? out : ((l % 2 == 0) ? scratch_a : scratch_b);
        const int rows = layout.size(l + 1), cols = layout.size(l);
        const float *bias = params + layout.bias_offset(l);
        if (half && l > 0 && l + 1 < L)
            dense_forward_half(half + layout.weight_offset(l), bias, rows, cols, x, batch, y, true);
        else
            dense_forward(nullptr, params + layout.weight_offset(l), bias, rows, cols, x, batch, y,
                          l + 1 < L);
        x = y;
    }
}

}  // namespace cac
