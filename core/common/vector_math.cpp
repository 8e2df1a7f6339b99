#include "core/common/vector_math.h"

#include <cmath>

#if defined(__AVX512F__) && defined(CAC_HAVE_MVEC)
#define CAC_VECTOR_MATH 1
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics (a known false
// positive); silenced for this file only.
#if !defined(__clang__)  // clang (the fuzz build) has no such warning
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

// glibc's libmvec, in the vector-function ABI's names: "e" for AVX-512, N16 / N8 lanes, one
// vector argument.
extern "C" {
__m512 _ZGVeN16v_tanhf(__m512);
__m512 _ZGVeN16v_expf(__m512);
__m512 _ZGVeN16v_log1pf(__m512);
__m512d _ZGVeN8v_log(__m512d);
__m512d _ZGVeN8v_cos(__m512d);
}
#endif

namespace cac {

#if defined(CAC_VECTOR_MATH)

namespace {

// f over x[0 .. n): full vectors, then the tail under a mask. The tail's unused lanes hold
// the value `pad`, which is in every function's domain, and are never stored.
template <class F>
void map16(const float *x, float *y, size_t n, float pad, F f) {
    size_t i = 0;
    for (; i + 16 <= n; i += 16) _mm512_storeu_ps(y + i, f(_mm512_loadu_ps(x + i)));
    if (i == n) return;
    const __mmask16 m = __mmask16((1u << (n - i)) - 1u);
    _mm512_mask_storeu_ps(y + i, m, f(_mm512_mask_loadu_ps(_mm512_set1_ps(pad), m, x + i)));
}

}  // namespace

void tanh_n(const float *x, float *y, size_t n) {
    map16(x, y, n, 0.0f, [](__m512 v) { return _ZGVeN16v_tanhf(v); });
}

void exp_n(const float *x, float *y, size_t n) {
    map16(x, y, n, 0.0f, [](__m512 v) { return _ZGVeN16v_expf(v); });
}

void softplus_n(const float *x, float *y, size_t n) {
    map16(x, y, n, 0.0f, [](__m512 v) {
        const __mmask16 big = _mm512_cmp_ps_mask(v, _mm512_set1_ps(20.0f), _CMP_GT_OQ);
        // exp overflows to inf for the large lanes; they take x instead.
        const __m512 s = _ZGVeN16v_log1pf(_ZGVeN16v_expf(v));
        return _mm512_mask_mov_ps(s, big, v);
    });
}

void box_muller_n(const double *u1, const double *u2, double *y, size_t n) {
    const __m512d minus2 = _mm512_set1_pd(-2.0), two_pi = _mm512_set1_pd(6.283185307179586);
    size_t i = 0;
    for (; i < n; i += 8) {
        const __mmask8 m = n - i >= 8 ? __mmask8(0xff) : __mmask8((1u << (n - i)) - 1u);
        const __m512d a = _mm512_mask_loadu_pd(_mm512_set1_pd(0.5), m, u1 + i);
        const __m512d b = _mm512_mask_loadu_pd(_mm512_set1_pd(0.0), m, u2 + i);
        const __m512d r = _mm512_sqrt_pd(_mm512_mul_pd(minus2, _ZGVeN8v_log(a)));
        _mm512_mask_storeu_pd(y + i, m, _mm512_mul_pd(r, _ZGVeN8v_cos(_mm512_mul_pd(two_pi, b))));
    }
}

#else

void tanh_n(const float *x, float *y, size_t n) {
    for (size_t i = 0; i < n; ++i) y[i] = std::tanh(x[i]);
}

void exp_n(const float *x, float *y, size_t n) {
    for (size_t i = 0; i < n; ++i) y[i] = std::exp(x[i]);
}

void softplus_n(const float *x, float *y, size_t n) {
    for (size_t i = 0; i < n; ++i) y[i] = x[i] > 20.0f ? x[i] : std::log1p(std::exp(x[i]));
}

void box_muller_n(const double *u1, const double *u2, double *y, size_t n) {
    for (size_t i = 0; i < n; ++i)
        y[i] = std::sqrt(-2.0 * std::log(u1[i])) * std::cos(6.283185307179586 * u2[i]);
}

#endif

}  // namespace cac
