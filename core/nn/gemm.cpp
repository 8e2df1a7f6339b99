#include "core/nn/gemm.h"

#include "core/common/aligned.h"
#include "core/nn/gemm_tiles.h"

// GCC 12 reports -W(maybe-)uninitialized inside its own AVX-512 intrinsics as Eigen
// instantiates them (a known false positive); it is silenced for this file only.
#pragma GCC diagnostic push
#if !defined(__clang__)  // clang has no such warning and would warn about the name
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#include <algorithm>
#include <vector>

namespace cac {

namespace ei = Eigen::internal;
using Blocking = ei::gemm_blocking_space<Eigen::ColMajor, float, float, Eigen::Dynamic,
                                         Eigen::Dynamic, Eigen::Dynamic, 1, false>;

struct GemmContext::Impl {
    Impl(int m, int n, int k) : blocking(m, n, k, 1, true) {
        blocking.allocateAll();  // also on AVX-512 builds, for a product too large to transpose
        if (tiles::available()) transposed.resize(size_t(m) * size_t(k));
    }
    Blocking blocking;
    Floats transposed;  // op(A) of a tn product, for the tiled kernel
};

GemmContext::GemmContext() = default;
GemmContext::GemmContext(int max_m, int max_n, int max_k)
    : impl_(std::make_unique<Impl>(max_m, max_n, max_k)) {}
GemmContext::~GemmContext() = default;
GemmContext::GemmContext(GemmContext &&) noexcept = default;
GemmContext &GemmContext::operator=(GemmContext &&) noexcept = default;

namespace {

// C's starting values when the product does not accumulate: the bias down every column, or 0.
void prologue(int m, int n, float *C, int ldc, bool accumulate, const GemmEpilogue &ep) {
    if (accumulate) return;
    for (int j = 0; j < n; ++j) {
        float *c = C + size_t(j) * ldc;
        if (ep.bias)
            for (int i = 0; i < m; ++i) c[i] = ep.bias[i];
        else
            std::fill(c, c + m, 0.0f);
    }
}

// The epilogue on column j of C (m rows), after a product that did not fuse it.
void epilogue_column(int m, int j, float *c, const GemmEpilogue &ep) {
    if (ep.relu)
        for (int i = 0; i < m; ++i) c[i] = c[i] > 0.0f ? c[i] : 0.0f;
    if (ep.gate) {
        const float *g = ep.gate + size_t(j) * ep.ldg;
        for (int i = 0; i < m; ++i) c[i] = g[i] > 0.0f ? c[i] : 0.0f;
    }
}

// C (+)= op(A) op(B) with the given storage orders, then the epilogue: the tiled kernel where
// the build has it, else Eigen's sequential kernel on the context's packing buffers (so it
// never allocates).
template <int LhsOrder, int RhsOrder>
void run(Blocking &blocking, Floats &transposed, int m, int n, int k, const float *A, int lda,
         const float *B, int ldb, float *C, int ldc, bool accumulate, const GemmEpilogue &ep) {
    if (m == 0 || n == 0) return;
    // Element (i, p) of op(A) and (p, j) of op(B), for either storage order.
    const size_t as = LhsOrder == Eigen::ColMajor ? 1 : size_t(lda);  // step in i
    const size_t ak = LhsOrder == Eigen::ColMajor ? size_t(lda) : 1;  // step in p
    const size_t bk = RhsOrder == Eigen::ColMajor ? 1 : size_t(ldb);  // step in p
    const size_t bs = RhsOrder == Eigen::ColMajor ? size_t(ldb) : 1;  // step in j
    // A one-wide product (a network's single output, or its gradient) wastes most of a
    // tiled kernel: as an outer product or a matrix-vector product it streams once.
    if (k == 1) {  // an outer product, a column at a time: its passes stay in L1
        for (int j = 0; j < n; ++j) {
            const float b = B[j * bs];
            float *c = C + size_t(j) * ldc;
            if (as == 1 && !accumulate && !ep.bias && !ep.relu && ep.gate) {
                // A delta through a ReLU (the output layer's input gradient) in one pass, with
                // the bits of the three below (0 + x is not x for x = -0).
                const float *g = ep.gate + size_t(j) * ep.ldg;
                for (int i = 0; i < m; ++i) c[i] = g[i] > 0.0f ? 0.0f + A[i] * b : 0.0f;
                continue;
            }
            prologue(m, 1, c, ldc, accumulate, ep);
            if (as == 1)  // contiguous: vectorized
                for (int i = 0; i < m; ++i) c[i] += A[i] * b;
            else
                for (int i = 0; i < m; ++i) c[i] += A[i * as] * b;
            epilogue_column(m, j, c, ep);
        }
        return;
    }
    if (k == 0) {  // nothing to multiply: C is its starting value
        prologue(m, n, C, ldc, accumulate, ep);
        apply_epilogue(m, n, C, ldc, ep);
        return;
    }
    if (m == 1 && ak == 1 && ldc == 1) {  // one row: C is a row vector
        prologue(m, n, C, ldc, accumulate, ep);
        if (bs == 1) {  // rows of op(B) are contiguous: a sum of scaled rows
            for (int p = 0; p < k; ++p) {
                const float a = A[p];
                const float *row = B + p * bk;
                for (int j = 0; j < n; ++j) C[j] += a * row[j];
            }
        } else {  // columns of op(B) are contiguous: C^T += op(B)^T a
            gemv_t(k, n, B, ldb, A, C, true);
        }
        apply_epilogue(m, n, C, ldc, ep);
        return;
    }
    if (RhsOrder == Eigen::RowMajor && LhsOrder == Eigen::ColMajor && m < 16 && n >= 32 &&
        !ep.bias && !ep.relu && !ep.gate && tiles::available() &&
        size_t(m) * size_t(n) <= transposed.size()) {
        // A few rows (the weight gradient of a narrow output layer) would fill few of a
        // tile's sixteen lanes: C^T = op(B)^T op(A)^T puts n on them instead. Each element is
        // still one chain of fused multiply-adds over p from its starting value: same bits.
        float *T = transposed.data();  // C^T, n x m, column-major
        if (accumulate)
            for (int j = 0; j < n; ++j)
                for (int r = 0; r < m; ++r) T[j + size_t(r) * n] = C[r + size_t(j) * ldc];
        tiles::product(n, m, k, B, size_t(ldb), A, size_t(lda), 1, T, size_t(n), accumulate,
                       GemmEpilogue{});
        for (int j = 0; j < n; ++j)
            for (int r = 0; r < m; ++r) C[r + size_t(j) * ldc] = T[j + size_t(r) * n];
        return;
    }
    if (tiles::available()) {
        if (LhsOrder == Eigen::ColMajor) {
            tiles::product(m, n, k, A, size_t(lda), B, bk, bs, C, size_t(ldc), accumulate, ep);
            return;
        }
        if (size_t(m) * size_t(k) <= transposed.size()) {
            float *T = transposed.data();  // op(A), m x k, column-major
            tiles::transpose(k, m, A, size_t(lda), T, size_t(m));
            tiles::product(m, n, k, T, size_t(m), B, bk, bs, C, size_t(ldc), accumulate, ep);
            return;
        }
    }
    prologue(m, n, C, ldc, accumulate, ep);
    ei::general_matrix_matrix_product<Eigen::Index, float, LhsOrder, false, float, RhsOrder, false,
                                      Eigen::ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc,
                                                               1.0f, blocking, nullptr);
    apply_epilogue(m, n, C, ldc, ep);
}

}  // namespace

void apply_epilogue(int m, int n, float *C, int ldc, const GemmEpilogue &ep) {
    if (!ep.relu && !ep.gate) return;
    for (int j = 0; j < n; ++j) epilogue_column(m, j, C + size_t(j) * ldc, ep);
}

void GemmContext::nn(int m, int n, int k, const float *A, int lda, const float *B, int ldb,
                     float *C, int ldc, bool accumulate, const GemmEpilogue &ep) {
    run<Eigen::ColMajor, Eigen::ColMajor>(impl_->blocking, impl_->transposed, m, n, k, A, lda, B,
                                          ldb, C, ldc, accumulate, ep);
}

void GemmContext::nt(int m, int n, int k, const float *A, int lda, const float *B, int ldb,
                     float *C, int ldc, bool accumulate, const GemmEpilogue &ep) {
    // B^T of a column-major n x k matrix is a row-major k x n one with the same stride.
    run<Eigen::ColMajor, Eigen::RowMajor>(impl_->blocking, impl_->transposed, m, n, k, A, lda, B,
                                          ldb, C, ldc, accumulate, ep);
}

void GemmContext::tn(int m, int n, int k, const float *A, int lda, const float *B, int ldb,
                     float *C, int ldc, bool accumulate, const GemmEpilogue &ep) {
    run<Eigen::RowMajor, Eigen::ColMajor>(impl_->blocking, impl_->transposed, m, n, k, A, lda, B,
                                          ldb, C, ldc, accumulate, ep);
}

using ConstMat = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
using ConstVec = Eigen::Map<const Eigen::VectorXf>;
using Vec = Eigen::Map<Eigen::VectorXf>;

namespace {

// One vector register's floats. (Sixteen on every build made GCC lower the arithmetic of an
// x86-64-v3 build through memory, several times slower: docs/performance.md.)
// aligned(4) lets a vector load or store any float address and may_alias lets it read float
// arrays; always cast to const VecN * in place, since a helper deducing that pointer type
// drops the aligned(4) and GCC then emits aligned loads.
#if defined(__AVX512F__)
constexpr int kLanes = 16;
#else
constexpr int kLanes = 8;  // one AVX register, two SSE ones
#endif
typedef float VecN __attribute__((vector_size(4 * kLanes), aligned(4), may_alias));

// How many accumulator vectors one pass may keep in registers: 32 AVX-512 registers, 16 AVX
// ones (an SSE build's vector is two registers).
#if defined(__AVX512F__)
constexpr int kMaxAccumulators = 16;
#elif defined(__AVX__)
constexpr int kMaxAccumulators = 8;
#else
constexpr int kMaxAccumulators = 4;
#endif

// y[0 .. kLanes NV) += A x for NV vectors of rows, each row summed as KU interleaved partial
// sums over the columns (column p into sum p mod KU), added in order at the end. Each column
// of A is read once, in order, and the NV x KU accumulators are independent chains of fused
// multiply-adds, enough to hide their latency: the product is bound by the rate at which A
// streams from cache.
template <int NV, int KU>
void gemv_rows(int k, const float *A, size_t lda, const float *x, float *y) {
    VecN acc[KU][NV];
    for (int u = 0; u < KU; ++u)
        for (int v = 0; v < NV; ++v)
            acc[u][v] = u == 0 ? *reinterpret_cast<const VecN *>(y + kLanes * v) : VecN{};
    int p = 0;
    for (; p + KU <= k; p += KU)
        for (int u = 0; u < KU; ++u) {
            const float *col = A + size_t(p + u) * lda;
            const float xp = x[p + u];
            for (int v = 0; v < NV; ++v)
                acc[u][v] += *reinterpret_cast<const VecN *>(col + kLanes * v) * xp;
        }
    for (; p < k; ++p) {
        const float *col = A + size_t(p) * lda;
        for (int v = 0; v < NV; ++v)
            acc[0][v] += *reinterpret_cast<const VecN *>(col + kLanes * v) * x[p];
    }
    for (int v = 0; v < NV; ++v) {
        VecN sum = acc[0][v];
        for (int u = 1; u < KU; ++u) sum += acc[u][v];
        *reinterpret_cast<VecN *>(y + kLanes * v) = sum;
    }
}

// Rows [r, rows) of a span in passes of NV vectors while they fit, then of fewer.
template <int NV, int KU>
void gemv_pieces(int &r, int rows, int k, const float *A, size_t lda, const float *x, float *y) {
    for (; r + kLanes * NV <= rows; r += kLanes * NV) gemv_rows<NV, KU>(k, A + r, lda, x, y + r);
    if constexpr (NV > 1) gemv_pieces<NV / 2, KU>(r, rows, k, A, lda, x, y);
}

// A span of rows (a multiple of 16) whose every row is summed with KU partial sums. A row's
// answer depends only on KU, not on how many rows share its pass, so every build with FMA
// (whatever its vector width and register count) gives the same bits; a build without it
// rounds each product before adding it.
template <int KU>
void gemv_span(int rows, int k, const float *A, size_t lda, const float *x, float *y) {
    constexpr int most = kMaxAccumulators / KU > 0 ? kMaxAccumulators / KU : 1;
    int r = 0;
    gemv_pieces<most, KU>(r, rows, k, A, lda, x, y);
}

}  // namespace

void gemv_n(int m, int k, const float *A, int lda, const float *x, float *y, bool accumulate) {
    if (!accumulate) std::fill(y, y + m, 0.0f);
    // Spans of 256 and 128 rows keep one sum per row; narrower ones split it so that at least
    // eight sixteen-row chains run at once.
    const size_t ld = size_t(lda);
    int i = 0;
    for (; i + 256 <= m; i += 256) gemv_span<1>(256, k, A + i, ld, x, y + i);
    for (; i + 128 <= m; i += 128) gemv_span<1>(128, k, A + i, ld, x, y + i);
    for (; i + 64 <= m; i += 64) gemv_span<2>(64, k, A + i, ld, x, y + i);
    for (; i + 32 <= m; i += 32) gemv_span<4>(32, k, A + i, ld, x, y + i);
    for (; i + 16 <= m; i += 16) gemv_span<8>(16, k, A + i, ld, x, y + i);
    if (i == m) return;
    // The last rows (fewer than 16, or a one-row output layer): Eigen's kernel, which for a
    // short column vectorizes along k instead.
    ConstMat a(A + i, m - i, k, Eigen::OuterStride<>(lda));
    Vec(y + i, m - i).noalias() += a * ConstVec(x, k);
}

void dot_accumulate(int k, const float *a, const float *x, float *y) {
    // Pointers to vectors rather than a helper returning one: on a build without AVX-512 a
    // function returning a 64-byte vector changes the calling convention (GCC's -Wpsabi).
    const VecN *va = reinterpret_cast<const VecN *>(a), *vx = reinterpret_cast<const VecN *>(x);
    VecN acc[4] = {};
    int p = 0;
    for (; p + 4 * kLanes <= k; p += 4 * kLanes)
        for (int u = 0; u < 4; ++u) acc[u] += va[p / kLanes + u] * vx[p / kLanes + u];
    for (; p + kLanes <= k; p += kLanes) acc[0] += va[p / kLanes] * vx[p / kLanes];
    const VecN lanes = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    float sum = 0.0f;
    for (int l = 0; l < kLanes; ++l) sum += lanes[l];
    for (; p < k; ++p) sum += a[p] * x[p];
    *y += sum;
}

void gemv_t(int m, int k, const float *A, int lda, const float *x, float *y, bool accumulate) {
    ConstMat a(A, m, k, Eigen::OuterStride<>(lda));
    Vec out(y, k);
    if (accumulate)
        out.noalias() += a.transpose() * ConstVec(x, m);
    else
        out.noalias() = a.transpose() * ConstVec(x, m);
}

namespace {

// NC columns at a time in blocks of 32 rows: the accumulators (NC x 32 floats) stay in
// vector registers while the loop streams through A once.
template <int NC>
void gemm_few_block(int m, int k, const float *A, int lda, const float *X, int ldx, float *Y,
                    int ldy) {
    constexpr int MR = 32;
    int i0 = 0;
    for (; i0 + MR <= m; i0 += MR) {
        float acc[NC][MR] = {};
        for (int p = 0; p < k; ++p) {
            const float *a = A + size_t(p) * lda + i0;
            for (int j = 0; j < NC; ++j) {
                const float x = X[p + size_t(j) * ldx];
                for (int i = 0; i < MR; ++i) acc[j][i] += a[i] * x;
            }
        }
        for (int j = 0; j < NC; ++j)
            for (int i = 0; i < MR; ++i) Y[i0 + i + size_t(j) * ldy] += acc[j][i];
    }
    for (; i0 < m; ++i0)  // the last rows of a width that is not a multiple of 32
        for (int j = 0; j < NC; ++j) {
            float acc = 0;
            for (int p = 0; p < k; ++p) acc += A[i0 + size_t(p) * lda] * X[p + size_t(j) * ldx];
            Y[i0 + size_t(j) * ldy] += acc;
        }
}

}  // namespace

void gemm_few(int m, int n, int k, const float *A, int lda, const float *X, int ldx, float *Y,
              int ldy) {
    int j = 0;
    for (; j + 8 <= n; j += 8)
        gemm_few_block<8>(m, k, A, lda, X + size_t(j) * ldx, ldx, Y + size_t(j) * ldy, ldy);
    for (; j + 4 <= n; j += 4)
        gemm_few_block<4>(m, k, A, lda, X + size_t(j) * ldx, ldx, Y + size_t(j) * ldy, ldy);
    switch (n - j) {
        case 3:
            gemm_few_block<3>(m, k, A, lda, X + size_t(j) * ldx, ldx, Y + size_t(j) * ldy, ldy);
            break;
        case 2:
            gemm_few_block<2>(m, k, A, lda, X + size_t(j) * ldx, ldx, Y + size_t(j) * ldy, ldy);
            break;
        case 1:
            gemv_n(m, k, A, lda, X + size_t(j) * ldx, Y + size_t(j) * ldy, true);
            break;
        default:
            break;
    }
}

}  // namespace cac

#pragma GCC diagnostic pop
