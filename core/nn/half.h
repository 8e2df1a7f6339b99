// IEEE binary16 ("half") storage of weights, for the optional half-precision safety queries
// (query_precision=half). A batch-1 query of the twin 3x256 safety critic reads four
// 256 x 256 float matrices, 1 MB, which does not stay in a 1 MB L2 beside everything else:
// the query then runs at the speed of L3. Stored as half, the same matrices take 512 KB and
// stay in L2 (the timings: docs/performance.md). Only storage is half: every product
// converts the weights to float exactly and accumulates in float.
#ifndef CAC_CORE_HALF_H
#define CAC_CORE_HALF_H

#include <cstddef>
#include <cstdint>

namespace cac {

// Round to nearest even, as the F16C instructions do; overflow gives infinity, NaN stays NaN.
uint16_t float_to_half(float x);
// Exact (every half is a float).
float half_to_float(uint16_t h);
// Whether every in[i] is finite and within the half range (|x| <= 65504), so that
// float_to_half gives no infinity.
bool fits_half(const float *in, size_t n);
// Whether this build's dense_forward_half runs on vectors (AVX-512, or AVX2 with F16C and
// FMA); without them it converts one weight at a time and is slower than float.
#if (defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)) || \
    (defined(__AVX2__) && defined(__F16C__) && defined(__FMA__))
#define CAC_HALF_VECTOR_PRODUCTS 1
#else
#define CAC_HALF_VECTOR_PRODUCTS 0
#endif
constexpr bool half_products_vectorized() {
    return CAC_HALF_VECTOR_PRODUCTS;
}
// out[i] = float_to_half(in[i]), vectorized where the build has F16C or AVX-512.
void floats_to_half(const float *in, size_t n, uint16_t *out);

// out (rows x batch) = W (rows x cols, column-major, half) * in (cols x batch) + b, then
// ReLU if relu. Each output sums b, then w_ij * in_j for j = 0, 1, ... in that order with
// one rounding per term (fused where the build has FMA), whatever the batch: a column's
// answer does not depend on which columns share its call.
void dense_forward_half(const uint16_t *w, const float *b, int rows, int cols, const float *in,
                        int batch, float *out, bool relu);

}  // namespace cac

#endif
