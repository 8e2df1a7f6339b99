#include "core/nn/half.h"

#include <cmath>
#include <cstring>
#if defined(__F16C__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

// The unit tests compile this file once more for each instruction set with a path below, in
// a namespace of its own, so that one test binary checks every path (tests/CMakeLists.txt).
#ifndef CAC_HALF_NAMESPACE
#define CAC_HALF_NAMESPACE cac
#endif

namespace CAC_HALF_NAMESPACE {

uint16_t float_to_half(float x) {
    uint32_t f;
    std::memcpy(&f, &x, sizeof f);
    const uint16_t sign = uint16_t((f >> 16) & 0x8000u);
    const uint32_t a = f & 0x7fffffffu;
    if (a > 0x7f800000u)  // NaN: quiet, the payload's top bits kept (as F16C does)
        return uint16_t(sign | 0x7e00u | ((a >> 13) & 0x3ffu));
    if (a >= 0x477ff000u) return uint16_t(sign | 0x7c00u);  // 65520 and up round to infinity
    if (a >= 0x38800000u) {  // normal in half: rebias the exponent, round the mantissa
        const uint32_t rounded = a + 0xfffu + ((a >> 13) & 1u);
        return uint16_t(sign | ((rounded - 0x38000000u) >> 13));
    }
    // Subnormal in half: the value in units of 2^-24, rounded to nearest even.
    const int shift = 126 - int(a >> 23);
    if (shift > 24) return sign;
    const uint32_t mant = (a & 0x7fffffu) | 0x800000u;
    uint32_t q = mant >> shift;
    const uint32_t rem = mant & ((1u << shift) - 1u), halfway = 1u << (shift - 1);
    if (rem > halfway || (rem == halfway && (q & 1u))) ++q;
    return uint16_t(sign | q);
}

float half_to_float(uint16_t h) {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    const uint32_t e = (h >> 10) & 0x1fu, m = h & 0x3ffu;
    uint32_t f;
    if (e == 0) {
        const float v = float(m) * 5.9604644775390625e-8f;  // m * 2^-24, exact
        std::memcpy(&f, &v, sizeof f);
        f |= sign;
    } else if (e == 31) {
        f = sign | 0x7f800000u | (m << 13);
    } else {
        f = sign | ((e + 112u) << 23) | (m << 13);
    }
    float out;
    std::memcpy(&out, &f, sizeof out);
    return out;
}

bool fits_half(const float *in, size_t n) {
    bool ok = true;
    for (size_t i = 0; i < n; ++i) ok &= std::fabs(in[i]) <= 65504.0f;  // false for NaN too
    return ok;
}

void floats_to_half(const float *in, size_t n, uint16_t *out) {
    size_t i = 0;
    // The rounding is in the immediate, so the host's MXCSR rounding mode does not matter.
    // (A masked form, as in load_half16 below.)
#if defined(__AVX512F__)
    for (; i + 16 <= n; i += 16)
        _mm256_storeu_si256(reinterpret_cast<__m256i *>(out + i),
                            _mm512_maskz_cvtps_ph(__mmask16(0xffff), _mm512_loadu_ps(in + i),
                                                  _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
#elif defined(__F16C__)
    for (; i + 8 <= n; i += 8)
        _mm_storeu_si128(reinterpret_cast<__m128i *>(out + i),
                         _mm256_cvtps_ph(_mm256_loadu_ps(in + i),
                                         _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC));
#endif
    for (; i < n; ++i) out[i] = float_to_half(in[i]);
}

#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)

namespace {

// Sixteen halves from p as floats; masked past the end of a column when not Full. (Masked
// forms throughout: GCC 12 reports the unmasked ones' undefined pass-through operand as
// maybe uninitialized. With an all-ones constant mask they are the plain instructions.)
template <bool Full>
__m512 load_half16(const uint16_t *p, __mmask16 mask) {
    if (Full)
        return _mm512_maskz_cvtph_ps(__mmask16(0xffff),
                                     _mm256_loadu_si256(reinterpret_cast<const __m256i *>(p)));
    return _mm512_maskz_cvtph_ps(mask, _mm256_maskz_loadu_epi16(mask, p));
}

// Rows [r0, r0 + 16 V) of C columns: V sixteen-row vectors (masked past `rows` unless Full)
// times each column's inputs, the C x V sums in registers through the whole pass over the
// inputs. One flat array, fully unrolled: GCC keeps a two-dimensional one in memory.
template <int V, int C, bool Full>
void half_tile(const uint16_t *w, const float *b, int rows, int cols, const float *in, float *out,
               int r0, bool relu) {
    __mmask16 mask[V];
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) {
        const int left = rows - r0 - 16 * v;
        mask[v] = left >= 16 ? __mmask16(0xffff) : left > 0 ? __mmask16((1u << left) - 1u) : 0;
    }
    __m512 acc[C * V];
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) {
        const __m512 bias = _mm512_maskz_loadu_ps(mask[v], b + r0 + 16 * v);
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) acc[c * V + v] = bias;
    }
    for (int j = 0; j < cols; ++j) {
        const uint16_t *col = w + size_t(j) * rows + r0;
        __m512 wv[V];
#pragma GCC unroll 16
        for (int v = 0; v < V; ++v) wv[v] = load_half16<Full>(col + 16 * v, mask[v]);
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) {
            const __m512 x = _mm512_set1_ps(in[size_t(c) * cols + j]);
#pragma GCC unroll 16
            for (int v = 0; v < V; ++v) acc[c * V + v] = _mm512_fmadd_ps(wv[v], x, acc[c * V + v]);
        }
    }
    const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c)
#pragma GCC unroll 16
        for (int v = 0; v < V; ++v) {
            const __m512 y = relu ? _mm512_maskz_max_ps(__mmask16(0xffff), acc[c * V + v], zero)
                                  : acc[c * V + v];
            _mm512_mask_storeu_ps(out + size_t(c) * rows + r0 + 16 * v, mask[v], y);
        }
}

// C columns through every row block: unmasked blocks, then a masked one for the rest.
template <int V, int C>
void half_columns(const uint16_t *w, const float *b, int rows, int cols, const float *in,
                  float *out, bool relu) {
    int r0 = 0;
    for (; r0 + 16 * V <= rows; r0 += 16 * V)
        half_tile<V, C, true>(w, b, rows, cols, in, out, r0, relu);
    if (r0 < rows) half_tile<V, C, false>(w, b, rows, cols, in, out, r0, relu);
}

// One column: 128 rows a pass (8 accumulators and 8 weight vectors). Several: 64 rows times 4
// columns, so each weight vector converted serves four samples.
constexpr int kVectorsAlone = 8, kVectorsInFours = 4;

}  // namespace

#elif defined(__AVX2__) && defined(__F16C__) && defined(__FMA__)

namespace {

__m256 load_half8(const uint16_t *p) {
    return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i *>(p)));
}

// Rows [r0, r0 + 8 V) of C columns with eight-row vectors, as the AVX-512 tile above (x86-64-v3
// builds, e.g. CAC_MARCH=x86-64-v3 for binaries that must run on other CPUs).
template <int V, int C>
void half_tile(const uint16_t *w, const float *b, int rows, int cols, const float *in, float *out,
               int r0, bool relu) {
    __m256 acc[C * V];
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) {
        const __m256 bias = _mm256_loadu_ps(b + r0 + 8 * v);
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) acc[c * V + v] = bias;
    }
    for (int j = 0; j < cols; ++j) {
        const uint16_t *col = w + size_t(j) * rows + r0;
        __m256 wv[V];
#pragma GCC unroll 16
        for (int v = 0; v < V; ++v) wv[v] = load_half8(col + 8 * v);
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) {
            const __m256 x = _mm256_set1_ps(in[size_t(c) * cols + j]);
#pragma GCC unroll 16
            for (int v = 0; v < V; ++v) acc[c * V + v] = _mm256_fmadd_ps(wv[v], x, acc[c * V + v]);
        }
    }
    const __m256 zero = _mm256_setzero_ps();
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c)
#pragma GCC unroll 16
        for (int v = 0; v < V; ++v)
            _mm256_storeu_ps(out + size_t(c) * rows + r0 + 8 * v,
                             relu ? _mm256_max_ps(acc[c * V + v], zero) : acc[c * V + v]);
}

// Rows [r0, rows), fewer than eight, one at a time with the same fused steps and order.
void half_rows(const uint16_t *w, const float *b, int rows, int cols, const float *in, float *out,
               int r0, bool relu) {
    for (int i = r0; i < rows; ++i) {
        float s = b[i];
        for (int j = 0; j < cols; ++j)
            s = std::fma(half_to_float(w[size_t(j) * rows + i]), in[j], s);
        out[i] = relu ? (s > 0.0f ? s : 0.0f) : s;
    }
}

template <int V, int C>
void half_columns(const uint16_t *w, const float *b, int rows, int cols, const float *in,
                  float *out, bool relu) {
    int r0 = 0;
    for (; r0 + 8 * V <= rows; r0 += 8 * V) half_tile<V, C>(w, b, rows, cols, in, out, r0, relu);
    for (; r0 + 8 <= rows; r0 += 8) half_tile<1, C>(w, b, rows, cols, in, out, r0, relu);
    if (r0 < rows)
        for (int c = 0; c < C; ++c)
            half_rows(w, b, rows, cols, in + size_t(c) * cols, out + size_t(c) * rows, r0, relu);
}

// Sixteen ymm registers: 4 accumulators and 4 weight vectors at batch 1; 2 x 4 columns and 2
// weight vectors for batches.
constexpr int kVectorsAlone = 4, kVectorsInFours = 2;

}  // namespace

#endif

#if CAC_HALF_VECTOR_PRODUCTS

// The vector paths: columns four at a time while they last, then one at a time.
void dense_forward_half(const uint16_t *w, const float *b, int rows, int cols, const float *in,
                        int batch, float *out, bool relu) {
    if (batch == 1) return half_columns<kVectorsAlone, 1>(w, b, rows, cols, in, out, relu);
    int c = 0;
    for (; c + 4 <= batch; c += 4)
        half_columns<kVectorsInFours, 4>(w, b, rows, cols, in + size_t(c) * cols,
                                         out + size_t(c) * rows, relu);
    for (; c < batch; ++c)
        half_columns<kVectorsInFours, 1>(w, b, rows, cols, in + size_t(c) * cols,
                                         out + size_t(c) * rows, relu);
}

#else

void dense_forward_half(const uint16_t *w, const float *b, int rows, int cols, const float *in,
                        int batch, float *out, bool relu) {
    for (int c = 0; c < batch; ++c) {
        float *y = out + size_t(c) * rows;
        const float *x = in + size_t(c) * cols;
        for (int i = 0; i < rows; ++i) y[i] = b[i];
        for (int j = 0; j < cols; ++j) {
            const uint16_t *col = w + size_t(j) * rows;
            for (int i = 0; i < rows; ++i) y[i] += half_to_float(col[i]) * x[j];
        }
        if (relu)
            for (int i = 0; i < rows; ++i) y[i] = y[i] > 0.0f ? y[i] : 0.0f;
    }
}

#endif

}  // namespace CAC_HALF_NAMESPACE
