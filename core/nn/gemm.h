// Matrix products of the MLPs: a register-tiled kernel of our own on AVX-512 builds
// (core/nn/gemm_tiles.h), Eigen's kernels on any other.
//
// Why not a BLAS: Debian's single-threaded OpenBLAS is not safe to call from several
// threads at once (its buffer allocator has no locks; our own tests caught corrupted
// results), and its threaded build starts a thread pool in the host process and is tuned
// through process-wide settings. Eigen's GEMM, compiled for the machine (CAC_MARCH) and
// given packing buffers made once, keeps up with OpenBLAS, keeps no global state and
// allocates nothing per call; the tiled kernel is faster still (bench/, docs/performance.md).
#ifndef CAC_CORE_GEMM_H
#define CAC_CORE_GEMM_H

#include <cstddef>
#include <memory>

namespace cac {

// What a product does to each element of C before storing it, fused into the product so
// that the networks' bias, ReLU and ReLU-derivative passes cost no extra sweep over C.
struct GemmEpilogue {
    const float *bias = nullptr;  // C(i, j) starts at bias[i] instead of 0 (not with accumulate)
    bool relu = false;            // then C(i, j) = max(C(i, j), 0)
    const float *gate = nullptr;  // then C(i, j) = 0 where gate[i + j * ldg] <= 0
    size_t ldg = 0;
};

// The epilogue's ReLU and gate on C (m x n, leading dimension ldc) as a separate sweep, for
// the products that do not fuse it (gemv_n, gemv_t, gemm_few). Not the bias: that is C's
// starting value.
void apply_epilogue(int m, int n, float *C, int ldc, const GemmEpilogue &ep);

// The buffers of one thread's matrix products, sized for the largest product it will run
// (any product with m <= max_m, n <= max_n, k <= max_k): Eigen's packing buffers, or the
// transpose that the tiled kernel (core/nn/gemm_tiles.h) needs for tn.
class GemmContext {
  public:
    GemmContext();
    GemmContext(int max_m, int max_n, int max_k);
    ~GemmContext();
    GemmContext(GemmContext &&) noexcept;
    GemmContext &operator=(GemmContext &&) noexcept;

    // Column-major C (m x n, leading dimension ldc) = [C +] op(A) op(B):
    // nn: A m x k, B k x n;  nt: A m x k, B n x k (C = A B^T);  tn: A k x m, B k x n.
    // The epilogue, if any, follows the product (and the accumulation).
    void nn(int m, int n, int k, const float *A, int lda, const float *B, int ldb, float *C,
            int ldc, bool accumulate, const GemmEpilogue &ep = {});
    void nt(int m, int n, int k, const float *A, int lda, const float *B, int ldb, float *C,
            int ldc, bool accumulate, const GemmEpilogue &ep = {});
    void tn(int m, int n, int k, const float *A, int lda, const float *B, int ldb, float *C,
            int ldc, bool accumulate, const GemmEpilogue &ep = {});

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// y = [y +] A x (gemv_n) or A^T x (gemv_t) for column-major A (m x k, leading dimension
// lda); stateless, reentrant and allocation-free.
void gemv_n(int m, int k, const float *A, int lda, const float *x, float *y, bool accumulate);
void gemv_t(int m, int k, const float *A, int lda, const float *x, float *y, bool accumulate);

// *y += a . x over k contiguous floats, in four chains of the build's vector width (sixteen
// lanes with AVX-512, eight otherwise, so the bits differ between such builds): a one-row
// output layer in the safety queries, which gemv_n's Eigen fallback sums in one chain.
void dot_accumulate(int k, const float *a, const float *x, float *y);

// Y (m x n) += A (m x k) X (k x n) for a few columns, without packing (stateless, reentrant,
// allocation-free): every column of A is read once per eight columns of X. For the batched
// safety queries, where a packed GEMM would need per-call buffers. (Not the tiled kernel: it
// reads A once per six columns, and the queries' weights stream from L3, so the fewer passes
// over A of eight columns at a time matter more there.)
void gemm_few(int m, int n, int k, const float *A, int lda, const float *X, int ldx, float *Y,
              int ldy);

}  // namespace cac

#endif
