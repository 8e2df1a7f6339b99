// The AUV pool's geometry and step (issue 3): one 9-beam scan of a 9-cube pool through the
// FCL broadphase, the same scan as a plain analytic loop over every box (no broadphase), and
// one environment step, internal and through the C API. These link cac_core, since the
// scan alone is not part of the public API.
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include "cac/cac.h"
#include "core/common/options.h"
#include "core/common/rng.h"
#include "sim/auv_pool.h"

namespace {

using cac::sim::AuvPool;
using cac::sim::Box2;

// A fixed set of layouts and free poses, so every variant scans the same cases.
struct Cases {
    std::vector<std::vector<Box2>> layouts;
    std::vector<cac::sim::AuvState> poses;
};

Cases make_cases(AuvPool &env, size_t n) {
    Cases c;
    cac::Rng rng(42);
    std::vector<float> obs(env.obs_dim());
    float h, l;
    while (c.poses.size() < n) {
        env.reset(rng.next_u64(), obs.data(), &h, &l);
        cac::sim::AuvState s;
        s.x = rng.uniform(-4.5, 4.5);
        s.y = rng.uniform(-4.5, 4.5);
        s.yaw = rng.uniform(-3.14159, 3.14159);
        env.set_state(s);
        if (env.world().hull_collides()) continue;
        c.layouts.push_back(env.world().obstacles());
        c.poses.push_back(s);
    }
    return c;
}

std::unique_ptr<AuvPool> make_env() {
    cac::Options o("");
    return std::make_unique<AuvPool>(cac::sim::auv_pool_params(o));
}

constexpr size_t kCases = 64;

void BM_AuvScanFcl(benchmark::State &state) {
    auto env = make_env();
    const Cases c = make_cases(*env, kCases);
    const size_t B = env->params().beams;
    size_t i = 0;
    double sink = 0;
    env->set_layout(c.layouts[0], 0, 0);
    for (auto _ : state) {
        const auto &s = c.poses[i];
        for (size_t k = 0; k < B; ++k)
            sink += env->world().ray_range(s.x, s.y, s.yaw + env->beam_angle(k), 10.0);
        i = (i + 1) % kCases;
    }
    benchmark::DoNotOptimize(sink);
    state.SetLabel("9 beams, 9 cubes + 4 walls, FCL broadphase + exact");
}

// The plain reference: every beam against every box (the same exact test), no culling.
void BM_AuvScanAnalytic(benchmark::State &state) {
    auto env = make_env();
    const Cases c = make_cases(*env, kCases);
    const size_t B = env->params().beams;
    env->set_layout(c.layouts[0], 0, 0);
    const std::vector<cac::sim::BoxFrame> boxes = env->world().frames();
    size_t i = 0;
    double sink = 0;
    for (auto _ : state) {
        const auto &s = c.poses[i];
        for (size_t k = 0; k < B; ++k) {
            const double a = s.yaw + env->beam_angle(k);
            const double ux = std::cos(a), uy = std::sin(a);
            double best = 10.0;
            for (const cac::sim::BoxFrame &b : boxes)
                best = std::min(best, cac::sim::ray_box_range(b, s.x, s.y, ux, uy));
            sink += best;
        }
        i = (i + 1) % kCases;
    }
    benchmark::DoNotOptimize(sink);
    state.SetLabel("9 beams, 9 cubes + 4 walls, every box");
}

// One step: PD tracking, FCL contact of the hull, the scan, the observation.
void BM_AuvStep(benchmark::State &state) {
    auto env = make_env();
    std::vector<float> obs(env->obs_dim());
    float h, l, a = 0.3f;
    uint64_t seed = 1;
    env->reset(seed, obs.data(), &h, &l);
    uint32_t t = 0;
    for (auto _ : state) {
        const cac::sim::StepOutcome o = env->step(&a, obs.data(), &h, &l);
        a = -a;
        if (o.terminated || ++t >= 300) {
            state.PauseTiming();
            env->reset(++seed, obs.data(), &h, &l);
            t = 0;
            state.ResumeTiming();
        }
    }
    benchmark::DoNotOptimize(obs.data());
}

// The same through the public API, with its checks and the episode's reward bookkeeping.
void BM_AuvStepCApi(benchmark::State &state) {
    cac_env *env = nullptr;
    if (cac_env_create("auv_pool", nullptr, 1, &env) != CAC_OK) {
        state.SkipWithError(cac_last_error());
        return;
    }
    float obs[17], a = 0.3f;
    cac_step_info info;
    cac_env_reset(env, obs, 17);
    uint32_t t = 0;
    for (auto _ : state) {
        cac_env_step(env, &a, 1, obs, 17, &info);
        a = -a;
        if (info.terminated || info.truncated || ++t >= 300) {
            state.PauseTiming();
            cac_env_reset(env, obs, 17);
            t = 0;
            state.ResumeTiming();
        }
    }
    cac_env_destroy(env);
}

void BM_AuvReset(benchmark::State &state) {
    auto env = make_env();
    std::vector<float> obs(env->obs_dim());
    float h, l;
    uint64_t seed = 1;
    for (auto _ : state) env->reset(++seed, obs.data(), &h, &l);
    benchmark::DoNotOptimize(obs.data());
}

BENCHMARK(BM_AuvScanFcl);
BENCHMARK(BM_AuvScanAnalytic);
BENCHMARK(BM_AuvStep);
BENCHMARK(BM_AuvStepCApi);
BENCHMARK(BM_AuvReset);

}  // namespace

BENCHMARK_MAIN();
