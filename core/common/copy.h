// Copies of a few floats (an observation, an action, one column of activations), done inline.
#pragma once

#include <cstddef>
#include <cstring>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace cac {

// dst[0 .. n) = src[0 .. n). For the short rows of a batch a libc memcpy call costs more than
// the copy, and GCC turns a plain copy loop back into that call; sixteen-float masked moves
// keep it inline where the build has them.
inline void copy_floats(float *dst, const float *src, size_t n) {
#if defined(__AVX512F__)
    size_t i = 0;
    for (; i + 16 <= n; i += 16) _mm512_storeu_ps(dst + i, _mm512_loadu_ps(src + i));
    if (i < n) {
        const __mmask16 tail = __mmask16((1u << (n - i)) - 1u);
        _mm512_mask_storeu_ps(dst + i, tail, _mm512_maskz_loadu_ps(tail, src + i));
    }
#else
    std::memcpy(dst, src, sizeof(float) * n);
#endif
}

}  // namespace cac
