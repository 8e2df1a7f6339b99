// The register-tiled matrix product behind GemmContext on AVX-512 machines.
//
// Why not Eigen's kernel there: at the shapes of these networks (a few hundred rows, a batch
// of 256 columns) Eigen packs both operands and runs a 48 x 4 tile of 12 accumulators, well
// short of the core's FMA rate. A 64 x 6 tile of 24 accumulators that reads A's columns and
// B's elements where they lie comes much closer (bench/bench_gemm.cpp; the figures in
// docs/performance.md), with no packing at all: A's 64-row slab and the six columns of B that
// one tile reads stay in L1 and L2 between tiles. The only copy is the transpose of A for
// C = A^T B (tn), since a tile needs A's columns contiguous along C's rows.
#ifndef CAC_CORE_GEMM_TILES_H
#define CAC_CORE_GEMM_TILES_H

#include <cstddef>

namespace cac {

struct GemmEpilogue;

namespace tiles {

// True when this build has the tiled kernel (compiled for AVX-512); otherwise the callers use
// Eigen's product, and product() and transpose() do nothing.
bool available();

// C (m x n, column-major, leading dimension ldc) = [C +] A B, then the epilogue, where A is
// column-major (m x k, leading dimension lda) and element (p, j) of B is B[p * bk + j * bs]:
// bk = 1, bs = ldb for a column-major B; bk = ldb, bs = 1 for the transpose of one.
void product(int m, int n, int k, const float *A, size_t lda, const float *B, size_t bk, size_t bs,
             float *C, size_t ldc, bool accumulate, const GemmEpilogue &ep);

// T (cols x rows, leading dimension ldt) = A^T for a column-major A (rows x cols, lda).
void transpose(int rows, int cols, const float *A, size_t lda, float *T, size_t ldt);

}  // namespace tiles
}  // namespace cac

#endif
