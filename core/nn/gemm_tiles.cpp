#include "core/nn/gemm_tiles.h"

#include "core/nn/gemm.h"

#if defined(__AVX512F__)
// GCC 12 reports -W(maybe-)uninitialized inside its own AVX-512 intrinsics (the
// _mm512_undefined_ps of the casts and shuffles, a known false positive); silenced here only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#if !defined(__clang__)  // clang (the fuzz build) has no such warning and warns about the name
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#endif

namespace cac {
namespace tiles {

#if defined(__AVX512F__)

bool available() {
    return true;
}

namespace {

constexpr int kRowVectors = 4;  // a tile is 4 x 16 = 64 rows ...
constexpr int kCols = 6;        // ... by 6 columns: 24 accumulators, 4 A loads, 6 broadcasts

// One tile: C[0 .. 16 MV) x [0 .. NR) of the product, with the last row vector limited to the
// lanes of `last` (the rows below m). The epilogue is applied in registers before the store.
template <int MV, int NR>
void tile(int k, const float *A, size_t lda, const float *B, size_t bk, size_t bs, float *C,
          size_t ldc, __mmask16 last, bool accumulate, const GemmEpilogue &ep, size_t row0,
          size_t col0) {
    __m512 c[NR][MV];
    __m512 start[MV];
#pragma GCC unroll 8
    for (int v = 0; v < MV; ++v) {
        const __mmask16 mask = v + 1 == MV ? last : __mmask16(0xffff);
        start[v] =
            ep.bias ? _mm512_maskz_loadu_ps(mask, ep.bias + row0 + 16 * v) : _mm512_setzero_ps();
    }
#pragma GCC unroll 8
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 8
        for (int v = 0; v < MV; ++v) {
            const __mmask16 mask = v + 1 == MV ? last : __mmask16(0xffff);
            c[j][v] = accumulate ? _mm512_maskz_loadu_ps(mask, C + j * ldc + 16 * v) : start[v];
        }
    const float *b[NR];
#pragma GCC unroll 8
    for (int j = 0; j < NR; ++j) b[j] = B + j * bs;
    for (int p = 0; p < k; ++p) {
        const float *col = A + size_t(p) * lda;
        __m512 a[MV];
#pragma GCC unroll 8
        for (int v = 0; v + 1 < MV; ++v) a[v] = _mm512_loadu_ps(col + 16 * v);
        a[MV - 1] = _mm512_maskz_loadu_ps(last, col + 16 * (MV - 1));
        const size_t off = size_t(p) * bk;
#pragma GCC unroll 8
        for (int j = 0; j < NR; ++j) {
            const __m512 bj = _mm512_set1_ps(b[j][off]);
#pragma GCC unroll 8
            for (int v = 0; v < MV; ++v) c[j][v] = _mm512_fmadd_ps(a[v], bj, c[j][v]);
        }
    }
    const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 8
    for (int j = 0; j < NR; ++j)
#pragma GCC unroll 8
        for (int v = 0; v < MV; ++v) {
            const __mmask16 mask = v + 1 == MV ? last : __mmask16(0xffff);
            __m512 x = c[j][v];
            if (ep.relu) x = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(x, zero, _CMP_GT_OQ), x);
            if (ep.gate) {
                const float *g = ep.gate + (col0 + j) * ep.ldg + row0 + 16 * v;
                const __mmask16 open =
                    _mm512_mask_cmp_ps_mask(mask, _mm512_maskz_loadu_ps(mask, g), zero, _CMP_GT_OQ);
                x = _mm512_maskz_mov_ps(open, x);
            }
            _mm512_mask_storeu_ps(C + j * ldc + 16 * v, mask, x);
        }
}

using TileFn = void (*)(int, const float *, size_t, const float *, size_t, size_t, float *, size_t,
                        __mmask16, bool, const GemmEpilogue &, size_t, size_t);

template <int MV, int... NR>
constexpr TileFn tile_row(int nr) {
    constexpr TileFn fns[] = {tile<MV, NR>...};
    return fns[nr - 1];
}

// Every (row vectors, columns) shape a product can end with, so the edges run the same code.
TileFn tile_for(int mv, int nr) {
    switch (mv) {
        case 1:
            return tile_row<1, 1, 2, 3, 4, 5, 6>(nr);
        case 2:
            return tile_row<2, 1, 2, 3, 4, 5, 6>(nr);
        case 3:
            return tile_row<3, 1, 2, 3, 4, 5, 6>(nr);
        default:
            return tile_row<4, 1, 2, 3, 4, 5, 6>(nr);
    }
}

}  // namespace

void product(int m, int n, int k, const float *A, size_t lda, const float *B, size_t bk, size_t bs,
             float *C, size_t ldc, bool accumulate, const GemmEpilogue &ep) {
    constexpr int kRows = 16 * kRowVectors;
    // Row slabs outside, columns inside: one slab of A (64 rows x k) is reused by every tile
    // of the row, and the six columns of B a tile reads are small enough to stay cached too.
    for (int i = 0; i < m; i += kRows) {
        const int rows = m - i < kRows ? m - i : kRows;
        const int mv = (rows + 15) / 16;
        const int tail = rows - 16 * (mv - 1);
        const __mmask16 last = __mmask16((1u << tail) - 1u);
        const TileFn full = tile_for(mv, kCols);
        int j = 0;
        for (; j + kCols <= n; j += kCols)
            full(k, A + i, lda, B + size_t(j) * bs, bk, bs, C + i + size_t(j) * ldc, ldc, last,
                 accumulate, ep, size_t(i), size_t(j));
        if (j < n)
            tile_for(mv, n - j)(k, A + i, lda, B + size_t(j) * bs, bk, bs, C + i + size_t(j) * ldc,
                                ldc, last, accumulate, ep, size_t(i), size_t(j));
    }
}

namespace {

// T[0..16) x [0..16) = the transpose of A's 16 x 16 block, in registers: pairs of elements,
// then pairs of pairs, then the four 128-bit quarters of each register change places.
void transpose16(const float *A, size_t lda, float *T, size_t ldt) {
    __m512 r[16], t[16];
    for (int j = 0; j < 16; ++j) r[j] = _mm512_loadu_ps(A + j * lda);
    for (int j = 0; j < 16; j += 2) {
        t[j] = _mm512_unpacklo_ps(r[j], r[j + 1]);
        t[j + 1] = _mm512_unpackhi_ps(r[j], r[j + 1]);
    }
    const auto pd = [](__m512 x) { return _mm512_castps_pd(x); };
    for (int j = 0; j < 16; j += 4) {
        r[j] = _mm512_castpd_ps(_mm512_unpacklo_pd(pd(t[j]), pd(t[j + 2])));
        r[j + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(pd(t[j]), pd(t[j + 2])));
        r[j + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(pd(t[j + 1]), pd(t[j + 3])));
        r[j + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(pd(t[j + 1]), pd(t[j + 3])));
    }
    for (int j = 0; j < 4; ++j) {
        t[j] = _mm512_shuffle_f32x4(r[j], r[j + 4], 0x88);
        t[j + 4] = _mm512_shuffle_f32x4(r[j], r[j + 4], 0xdd);
        t[j + 8] = _mm512_shuffle_f32x4(r[j + 8], r[j + 12], 0x88);
        t[j + 12] = _mm512_shuffle_f32x4(r[j + 8], r[j + 12], 0xdd);
    }
    for (int j = 0; j < 4; ++j) {
        r[j] = _mm512_shuffle_f32x4(t[j], t[j + 8], 0x88);
        r[j + 8] = _mm512_shuffle_f32x4(t[j], t[j + 8], 0xdd);
        r[j + 4] = _mm512_shuffle_f32x4(t[j + 4], t[j + 12], 0x88);
        r[j + 12] = _mm512_shuffle_f32x4(t[j + 4], t[j + 12], 0xdd);
    }
    for (int i = 0; i < 16; ++i) _mm512_storeu_ps(T + i * ldt, r[i]);
}

void transpose_elements(int i0, int i1, int j0, int j1, const float *A, size_t lda, float *T,
                        size_t ldt) {
    for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) T[j + size_t(i) * ldt] = A[i + size_t(j) * lda];
}

}  // namespace

void transpose(int rows, int cols, const float *A, size_t lda, float *T, size_t ldt) {
    int i0 = 0;
    for (; i0 + 16 <= rows; i0 += 16) {
        int j0 = 0;
        for (; j0 + 16 <= cols; j0 += 16)
            transpose16(A + i0 + size_t(j0) * lda, lda, T + j0 + size_t(i0) * ldt, ldt);
        transpose_elements(i0, i0 + 16, j0, cols, A, lda, T, ldt);
    }
    transpose_elements(i0, rows, 0, cols, A, lda, T, ldt);
}

#else  // no AVX-512: GemmContext keeps Eigen's product

bool available() {
    return false;
}

void product(int, int, int, const float *, size_t, const float *, size_t, size_t, float *, size_t,
             bool, const GemmEpilogue &) {}

void transpose(int, int, const float *, size_t, float *, size_t) {}

#endif

}  // namespace tiles
}  // namespace cac

#if defined(__AVX512F__)
#pragma GCC diagnostic pop
#endif
