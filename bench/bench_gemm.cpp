// The networks' matrix products at the shapes of a gradient step: GemmContext (the tiled
// AVX-512 kernel on such builds) beside Eigen's own product and single-threaded OpenBLAS on
// the same operands in the same run, with the FLOP rate of each, and the rate of a plain loop
// of independent FMAs (what one core can do at most). Shapes: M x N x K of C = op(A) op(B), N the
// batch of 256 for the forward (nn) and input-gradient (tn) products, the layer's inputs for the
// weight gradient (nt).
#include <benchmark/benchmark.h>
#include <dlfcn.h>

// GCC 12 reports -W(maybe-)uninitialized inside its own AVX-512 intrinsics (a known false
// positive, as in core/nn/gemm.cpp and core/nn/gemm_tiles.cpp).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>
#include <algorithm>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <string>
#include <vector>

#include "core/common/aligned.h"
#include "core/nn/gemm.h"
#include "core/nn/half.h"

namespace {

namespace ei = Eigen::internal;
using Blocking = ei::gemm_blocking_space<Eigen::ColMajor, float, float, Eigen::Dynamic,
                                         Eigen::Dynamic, Eigen::Dynamic, 1, false>;

enum class Op { nn, nt, tn };

struct Operands {
    cac::Floats a, b, c;  // aligned as the library's arrays are
    Operands(int m, int n, int k) : a(size_t(m) * k), b(size_t(k) * n), c(size_t(m) * n) {
        for (size_t i = 0; i < a.size(); ++i) a[i] = float(int(i % 17) - 8) / 16.0f;
        for (size_t i = 0; i < b.size(); ++i) b[i] = float(int(i % 13) - 6) / 16.0f;
    }
};

void set_rate(benchmark::State &state, int m, int n, int k) {
    state.counters["FLOP/s"] =
        benchmark::Counter(2.0 * m * n * k, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_GemmContext(benchmark::State &state, Op op, int m, int n, int k) {
    Operands x(m, n, k);
    cac::GemmContext ctx(m, n, k);  // as MlpWorkspace makes it: sized for the product
    for (auto _ : state) {
        if (op == Op::nn) ctx.nn(m, n, k, x.a.data(), m, x.b.data(), k, x.c.data(), m, false);
        if (op == Op::nt) ctx.nt(m, n, k, x.a.data(), m, x.b.data(), n, x.c.data(), m, false);
        if (op == Op::tn) ctx.tn(m, n, k, x.a.data(), k, x.b.data(), k, x.c.data(), m, false);
        benchmark::ClobberMemory();
    }
    set_rate(state, m, n, k);
}

// Eigen's sequential GEMM kernel with packing buffers made once: GemmContext's product on
// builds without AVX-512, and on every build before the tiled kernel.
template <int LhsOrder, int RhsOrder>
void eigen_gemm(Blocking &blocking, int m, int n, int k, const float *A, int lda, const float *B,
                int ldb, float *C, int ldc) {
    for (int j = 0; j < n; ++j) std::fill(C + size_t(j) * ldc, C + size_t(j) * ldc + m, 0.0f);
    ei::general_matrix_matrix_product<Eigen::Index, float, LhsOrder, false, float, RhsOrder, false,
                                      Eigen::ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc,
                                                               1.0f, blocking, nullptr);
}

void BM_EigenProduct(benchmark::State &state, Op op, int m, int n, int k) {
    Operands x(m, n, k);
    Blocking blocking(m, n, k, 1, true);
    blocking.allocateAll();
    for (auto _ : state) {
        if (op == Op::nn)
            eigen_gemm<Eigen::ColMajor, Eigen::ColMajor>(blocking, m, n, k, x.a.data(), m,
                                                         x.b.data(), k, x.c.data(), m);
        if (op == Op::nt)
            eigen_gemm<Eigen::ColMajor, Eigen::RowMajor>(blocking, m, n, k, x.a.data(), m,
                                                         x.b.data(), n, x.c.data(), m);
        if (op == Op::tn)
            eigen_gemm<Eigen::RowMajor, Eigen::ColMajor>(blocking, m, n, k, x.a.data(), k,
                                                         x.b.data(), k, x.c.data(), m);
        benchmark::ClobberMemory();
    }
    set_rate(state, m, n, k);
}

// Debian's single-threaded OpenBLAS, opened at run time if it is there (the library does not
// link a BLAS; core/nn/gemm.h says why), the product a PyTorch build on Debian runs on. Run
// with OPENBLAS_CORETYPE unset, or it uses the kernels that variable names.
using Sgemm = void (*)(int, int, int, int, int, int, float, const float *, int, const float *, int,
                       float, float *, int);
using Sgemv = void (*)(int, int, int, int, float, const float *, int, const float *, int, float,
                       float *, int);
void *openblas_symbol(const char *name) {
    static void *lib =
        dlopen("/usr/lib/x86_64-linux-gnu/openblas-serial/libopenblas.so.0", RTLD_NOW | RTLD_LOCAL);
    return lib ? dlsym(lib, name) : nullptr;
}
Sgemm openblas_sgemm() {
    return reinterpret_cast<Sgemm>(openblas_symbol("cblas_sgemm"));
}
Sgemv openblas_sgemv() {
    return reinterpret_cast<Sgemv>(openblas_symbol("cblas_sgemv"));
}

void BM_OpenBlas(benchmark::State &state, Op op, int m, int n, int k) {
    const Sgemm sgemm = openblas_sgemm();
    if (!sgemm) {
        state.SkipWithError("no openblas-serial/libopenblas.so.0");
        return;
    }
    constexpr int kColMajor = 102, kNoTrans = 111, kTrans = 112;  // cblas.h's values
    Operands x(m, n, k);
    for (auto _ : state) {
        if (op == Op::nn)
            sgemm(kColMajor, kNoTrans, kNoTrans, m, n, k, 1.0f, x.a.data(), m, x.b.data(), k, 0.0f,
                  x.c.data(), m);
        if (op == Op::nt)
            sgemm(kColMajor, kNoTrans, kTrans, m, n, k, 1.0f, x.a.data(), m, x.b.data(), n, 0.0f,
                  x.c.data(), m);
        if (op == Op::tn)
            sgemm(kColMajor, kTrans, kNoTrans, m, n, k, 1.0f, x.a.data(), k, x.b.data(), k, 0.0f,
                  x.c.data(), m);
        benchmark::ClobberMemory();
    }
    set_rate(state, m, n, k);
}

// ---- batch-1 matrix-vector products: the floor of a safety query ----------------------
//
// A batch-1 query of the twin 3x256 critic is four 256 x 256 matrix-vector products, each
// on the previous one's output, and little else. These run `count` such products in turn,
// each on its own matrix (1: one matrix, 256 KB, hot in L2; 2: one critic's two hidden
// layers; 4: the twin's four, 1 MB), so the time per pass is what the query cannot go
// under, at the bandwidth the cache gives for that working set.
constexpr int kWidth = 256;

struct MatrixChain {
    std::vector<cac::Floats> w;
    std::vector<cac::Halves> h;
    cac::Floats x, y, bias;
    explicit MatrixChain(int count) : w(count), h(count), x(kWidth), y(kWidth), bias(kWidth) {
        for (int c = 0; c < count; ++c) {
            w[c].resize(size_t(kWidth) * kWidth);
            for (size_t i = 0; i < w[c].size(); ++i)
                w[c][i] = float(int((i + c) % 17) - 8) / 512.0f;
            h[c].resize(w[c].size());
            cac::floats_to_half(w[c].data(), w[c].size(), h[c].data());
        }
        for (int i = 0; i < kWidth; ++i) x[i] = float(i % 7) / 7.0f;
    }
};

// Runs product(c, in, out) for c = 0 .. count-1 per iteration, each product's output the next
// one's input, and reports the weight bytes read per second (`element` bytes a weight).
template <class Product>
void run_chain(benchmark::State &state, MatrixChain &m, size_t element, Product product) {
    const int count = int(m.w.size());
    for (auto _ : state) {
        for (int c = 0; c < count; ++c)
            product(c, c % 2 ? m.y.data() : m.x.data(), c % 2 ? m.x.data() : m.y.data());
        benchmark::ClobberMemory();
    }
    state.counters["bytes/s"] = benchmark::Counter(double(count) * kWidth * kWidth * element,
                                                   benchmark::Counter::kIsIterationInvariantRate);
}

void BM_GemvChain(benchmark::State &state, int count) {
    MatrixChain m(count);
    run_chain(state, m, sizeof(float), [&](int c, const float *in, float *out) {
        cac::gemv_n(kWidth, kWidth, m.w[c].data(), kWidth, in, out, false);
    });
}

// The same through the half weights of query_precision=half (half the bytes).
void BM_GemvChainHalf(benchmark::State &state, int count) {
    MatrixChain m(count);
    run_chain(state, m, sizeof(uint16_t), [&](int c, const float *in, float *out) {
        cac::dense_forward_half(m.h[c].data(), m.bias.data(), kWidth, kWidth, in, 1, out, false);
    });
}

// OpenBLAS's sgemv on the same matrices, for scale.
void BM_GemvChainOpenBlas(benchmark::State &state, int count) {
    const Sgemv sgemv = openblas_sgemv();
    if (!sgemv) {
        state.SkipWithError("no openblas-serial/libopenblas.so.0");
        return;
    }
    constexpr int kColMajor = 102, kNoTrans = 111;
    MatrixChain m(count);
    run_chain(state, m, sizeof(float), [&](int c, const float *in, float *out) {
        sgemv(kColMajor, kNoTrans, kWidth, kWidth, 1.0f, m.w[c].data(), kWidth, in, 1, 0.0f, out,
              1);
    });
}

#if defined(__AVX512F__)
// Sixteen independent chains of fused multiply-adds on 16 floats each: the core's peak.
void BM_FmaPeak(benchmark::State &state) {
    __m512 acc[16];
    for (int i = 0; i < 16; ++i) acc[i] = _mm512_set1_ps(float(i) * 1e-3f);
    const __m512 a = _mm512_set1_ps(0.999f), b = _mm512_set1_ps(1e-4f);
    constexpr int kRounds = 1024;
    for (auto _ : state) {
        for (int r = 0; r < kRounds; ++r) {
            for (int i = 0; i < 16; ++i) acc[i] = _mm512_fmadd_ps(acc[i], a, b);
            asm volatile("" : : "v"(acc[0]));  // the loop is not folded away
        }
    }
    float sum = 0;
    for (int i = 0; i < 16; ++i) sum += _mm512_reduce_add_ps(acc[i]);
    benchmark::DoNotOptimize(sum);
    state.counters["FLOP/s"] =
        benchmark::Counter(2.0 * 16 * 16 * kRounds, benchmark::Counter::kIsIterationInvariantRate);
}
#endif

struct Shape {
    const char *name;
    Op op;
    int m, n, k;
};

// AUV: hidden 256, input 18 (obs 17 + action); cart-pole: hidden 64, input 5.
const Shape kShapes[] = {
    {"auv_hidden_forward_nn", Op::nn, 256, 256, 256},
    {"auv_hidden_wgrad_nt", Op::nt, 256, 256, 256},
    {"auv_hidden_xgrad_tn", Op::tn, 256, 256, 256},
    {"auv_input_forward_nn", Op::nn, 256, 256, 18},
    {"auv_input_wgrad_nt", Op::nt, 256, 18, 256},
    {"cartpole_hidden_forward_nn", Op::nn, 64, 256, 64},
    {"cartpole_hidden_wgrad_nt", Op::nt, 64, 64, 256},
    {"cartpole_hidden_xgrad_tn", Op::tn, 64, 256, 64},
};

}  // namespace

int main(int argc, char **argv) {
#if defined(__AVX512F__)
    benchmark::RegisterBenchmark("BM_FmaPeak", BM_FmaPeak);
#endif
    for (const Shape &s : kShapes) {
        const std::string shape = std::string(s.name) + "/" + std::to_string(s.m) + "x" +
                                  std::to_string(s.n) + "x" + std::to_string(s.k);
        benchmark::RegisterBenchmark(("BM_GemmContext/" + shape).c_str(), BM_GemmContext, s.op, s.m,
                                     s.n, s.k)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("BM_EigenProduct/" + shape).c_str(), BM_EigenProduct, s.op,
                                     s.m, s.n, s.k)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("BM_OpenBlas/" + shape).c_str(), BM_OpenBlas, s.op, s.m, s.n,
                                     s.k)
            ->Unit(benchmark::kMicrosecond);
    }
    for (int count : {1, 2, 4}) {
        const std::string n = "/256x256x" + std::to_string(count);
        benchmark::RegisterBenchmark(("BM_GemvChain" + n).c_str(), BM_GemvChain, count)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("BM_GemvChainHalf" + n).c_str(), BM_GemvChainHalf, count)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("BM_GemvChainOpenBlas" + n).c_str(), BM_GemvChainOpenBlas,
                                     count)
            ->Unit(benchmark::kMicrosecond);
    }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}

#pragma GCC diagnostic pop
