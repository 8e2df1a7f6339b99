// Benchmarks of cac's two hot paths through the public C API, as a host calls them:
//
//   BM_GradientStep/<shape>/<stage>/<threads>   one cac_agent_update(agent, 1)
//   BM_QuerySafety/<shape>/<Q|V>                 cac_query_safety at batch 1
//   BM_QuerySafetyBatch/<shape>/<Q|V>/<n>        cac_query_safety_batch with n rows
//   BM_PublishCost/auv/<every_step|never>        AUV stage-2 steps with and without publishing
//                                                the query snapshot after each
//   BM_QueryDuringTraining/auv/<Q|shield>/<idle|training>   a query or cac_shield while
//                                                another thread trains the agent (or not)
//   BM_ExportLoad/auv                            cac_agent_load of an exported certificate
//
// Q: with an action, Q1(s, a) = min of the twin safety critics. V: without, V1(s) = the
// actor's deterministic action, then the twin critics. Shapes (kStepShapes / kQueryShapes)
// are the paper's AUV networks, the cart-pole example's, and those of the PyTorch reference
// scripts in bench/reference.
// bench/run_benchmarks.sh runs this program and the PyTorch scripts and prints a table.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cac/cac.h"

namespace {

struct StepShape {
    const char *name;
    size_t obs_dim, act_dim;
    const char *options;  // network shape and batch; warmup/buffer/threads are added
    int stage;
    int threads;
    benchmark::TimeUnit unit;
};

// AUV: the paper's networks (obs 17, critics 3x256, actor 2x256, batch 256), whose
// query_precision=auto is half (the half copy refreshed at every update); auv_float:
// query_precision=float, without it. cartpole_b256: the networks and batch of
// examples/train_cartpole.c; cartpole: the same at batch 128. cartpole_c3x64_b256: the exact
// shape of bench/reference/torch_cac_update.py at H=64 (its critics always have 3 hidden
// layers).
const StepShape kStepShapes[] = {
    {"auv", 17, 1, "critic_hidden=256,256,256;actor_hidden=256,256;batch=256", 2, 1,
     benchmark::kMillisecond},
    {"auv", 17, 1, "critic_hidden=256,256,256;actor_hidden=256,256;batch=256", 2, 2,
     benchmark::kMillisecond},
    {"auv", 17, 1, "critic_hidden=256,256,256;actor_hidden=256,256;batch=256", 1, 1,
     benchmark::kMillisecond},
    // The same without the safety critic's half copy: what refreshing it costs.
    {"auv_float", 17, 1,
     "critic_hidden=256,256,256;actor_hidden=256,256;batch=256;query_precision=float", 2, 1,
     benchmark::kMillisecond},
    // Stage 2 with the paper's first-order rule alone: what the step check costs.
    {"auv_first_order", 17, 1,
     "critic_hidden=256,256,256;actor_hidden=256,256;batch=256;restrict_check=none", 2, 1,
     benchmark::kMillisecond},
    {"cartpole", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=128", 1, 1,
     benchmark::kMicrosecond},
    {"cartpole", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=128", 2, 1,
     benchmark::kMicrosecond},
    {"cartpole", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=128", 2, 2,
     benchmark::kMicrosecond},
    {"cartpole_b256", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=256", 1, 1,
     benchmark::kMicrosecond},
    {"cartpole_b256", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=256", 2, 1,
     benchmark::kMicrosecond},
    {"cartpole_b256", 4, 1, "critic_hidden=64,64;actor_hidden=64,64;batch=256", 2, 2,
     benchmark::kMicrosecond},
    {"cartpole_c3x64_b256", 4, 1, "critic_hidden=64,64,64;actor_hidden=64,64;batch=256", 1, 1,
     benchmark::kMicrosecond},
    {"cartpole_c3x64_b256", 4, 1, "critic_hidden=64,64,64;actor_hidden=64,64;batch=256", 2, 1,
     benchmark::kMicrosecond},
};

struct QueryShape {
    const char *name;
    size_t obs_dim, act_dim;
    const char *options;
};

// Defaults (query_precision=auto: half for 3x256, float below) beside the other precision,
// at 3x256 and at 2x256, the largest twin that auto keeps in float.
const QueryShape kQueryShapes[] = {
    {"c3x256_obs17", 17, 1, "critic_hidden=256,256,256;actor_hidden=256,256"},
    {"c3x256_obs17_float", 17, 1,
     "critic_hidden=256,256,256;actor_hidden=256,256;query_precision=float"},
    {"c2x256_obs17", 17, 1, "critic_hidden=256,256;actor_hidden=256,256"},
    {"c2x256_obs17_half", 17, 1, "critic_hidden=256,256;actor_hidden=256,256;query_precision=half"},
    {"c2x64_obs4", 4, 1, "critic_hidden=64,64;actor_hidden=64,64"},
};

constexpr size_t kBarriers = 2;
constexpr size_t kTransitions = 4096;  // >= every batch above, < buffer
constexpr size_t kBatchRows = 64;

std::string full_options(const char *shape_options, int threads) {
    return std::string(shape_options) + ";warmup=0;buffer=10000;threads=" + std::to_string(threads);
}

// Creates an agent; on failure reports through the state and returns NULL.
cac_agent *make_agent(benchmark::State &state, size_t obs_dim, size_t act_dim,
                      const std::string &options) {
    cac_agent *agent = nullptr;
    if (cac_agent_create(obs_dim, act_dim, options.c_str(), 1234, &agent) != CAC_OK) {
        state.SkipWithError(cac_last_error());
        return nullptr;
    }
    return agent;
}

// Stores n random, finite transitions (obs ~ N(0,1), actions in [-1, 1], two barriers).
bool fill_replay(benchmark::State &state, cac_agent *agent, size_t obs_dim, size_t act_dim,
                 size_t n) {
    std::mt19937 gen(42);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
    std::vector<float> obs(obs_dim), next_obs(obs_dim), action(act_dim);
    float barrier[kBarriers], next_barrier[kBarriers];
    for (size_t i = 0; i < n; ++i) {
        for (auto &x : obs) x = normal(gen);
        for (auto &x : next_obs) x = normal(gen);
        for (auto &x : action) x = uniform(gen);
        for (size_t k = 0; k < kBarriers; ++k) {
            barrier[k] = uniform(gen);
            next_barrier[k] = uniform(gen);
        }
        cac_transition t;
        t.obs = obs.data();
        t.action = action.data();
        t.next_obs = next_obs.data();
        t.barrier = barrier;
        t.next_barrier = next_barrier;
        t.n_barriers = kBarriers;
        t.lyapunov = std::abs(normal(gen));
        t.next_lyapunov = std::abs(normal(gen));
        t.terminated = (i % 97 == 96);
        t.truncated = 0;
        if (cac_agent_observe(agent, &t) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            return false;
        }
    }
    return true;
}

void BM_GradientStep(benchmark::State &state, StepShape shape) {
    cac_agent *agent =
        make_agent(state, shape.obs_dim, shape.act_dim, full_options(shape.options, shape.threads));
    if (!agent) return;
    if (!fill_replay(state, agent, shape.obs_dim, shape.act_dim, kTransitions) ||
        cac_agent_set_stage(agent, shape.stage) != CAC_OK ||
        cac_agent_update(agent, 5) != CAC_OK) {  // warm: Adam moments, caches, pool
        if (!state.error_occurred()) state.SkipWithError(cac_last_error());
        cac_agent_destroy(agent);
        return;
    }
    for (auto _ : state) {
        if (cac_agent_update(agent, 1) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
    }
    state.SetItemsProcessed(state.iterations());  // items_per_second = gradient steps/s
    cac_train_stats stats;
    // Refused steps (non-finite gradients) would make the timing meaningless: flag them.
    if (cac_agent_stats(agent, &stats) == CAC_OK && stats.refused_steps > 0)
        state.counters["refused_steps"] = double(stats.refused_steps);
    cac_agent_destroy(agent);
}

// Random query inputs, a few distinct rows so that each call reads fresh values.
struct QueryInputs {
    std::vector<float> obs, act;
    QueryInputs(size_t rows, size_t obs_dim, size_t act_dim)
        : obs(rows * obs_dim), act(rows * act_dim) {
        std::mt19937 gen(7);
        std::normal_distribution<float> normal(0.0f, 1.0f);
        std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
        for (auto &x : obs) x = normal(gen);
        for (auto &x : act) x = uniform(gen);
    }
};

void BM_QuerySafety(benchmark::State &state, QueryShape shape, bool with_action) {
    cac_agent *agent =
        make_agent(state, shape.obs_dim, shape.act_dim, full_options(shape.options, 1));
    if (!agent) return;
    constexpr size_t kRows = 16;
    const QueryInputs in(kRows, shape.obs_dim, shape.act_dim);
    cac_safety out;
    size_t r = 0;
    for (auto _ : state) {
        const float *obs = &in.obs[r * shape.obs_dim];
        const float *act = with_action ? &in.act[r * shape.act_dim] : nullptr;
        if (cac_query_safety(agent, obs, shape.obs_dim, act, with_action ? shape.act_dim : 0,
                             &out) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
        benchmark::DoNotOptimize(out);
        r = (r + 1) % kRows;
    }
    state.counters["queries_per_s"] =
        benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
    cac_agent_destroy(agent);
}

void BM_QuerySafetyBatch(benchmark::State &state, QueryShape shape, bool with_action) {
    cac_agent *agent =
        make_agent(state, shape.obs_dim, shape.act_dim, full_options(shape.options, 1));
    if (!agent) return;
    const size_t n = kBatchRows;
    const QueryInputs in(n, shape.obs_dim, shape.act_dim);
    std::vector<cac_safety> out(n);
    for (auto _ : state) {
        if (cac_query_safety_batch(agent, n, in.obs.data(), shape.obs_dim,
                                   with_action ? in.act.data() : nullptr,
                                   with_action ? shape.act_dim : 0, out.data()) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
        benchmark::DoNotOptimize(out.data());
        benchmark::ClobberMemory();
    }
    state.counters["queries_per_s"] =
        benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
    // Seconds per query (the console prints it with an SI prefix, e.g. 1.2u = 1.2 us).
    state.counters["s_per_query"] = benchmark::Counter(
        double(n), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
    cac_agent_destroy(agent);
}

// ---- the safety runtime ----------------------------------------------------------------

constexpr const char *kAuv = "critic_hidden=256,256,256;actor_hidden=256,256;batch=256";

// The AUV stage-2 step with the query snapshot published after every step (publish_every=1,
// the default) or, for the difference, practically never: the publication's cost.
void BM_PublishCost(benchmark::State &state, int64_t publish_every) {
    cac_agent *agent = make_agent(
        state, 17, 1, full_options(kAuv, 1) + ";publish_every=" + std::to_string(publish_every));
    if (!agent) return;
    if (!fill_replay(state, agent, 17, 1, kTransitions) ||
        cac_agent_set_stage(agent, 2) != CAC_OK || cac_agent_update(agent, 5) != CAC_OK) {
        if (!state.error_occurred()) state.SkipWithError(cac_last_error());
        cac_agent_destroy(agent);
        return;
    }
    // cac_agent_update publishes once at its end whatever publish_every: one call of many
    // steps keeps that final copy out of the per-step figure.
    constexpr uint32_t kSteps = 8;
    for (auto _ : state) {
        if (cac_agent_update(agent, kSteps) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
    }
    state.counters["s_per_step"] =
        benchmark::Counter(double(kSteps), benchmark::Counter::kIsIterationInvariantRate |
                                               benchmark::Counter::kInvert);
    cac_agent_destroy(agent);
}

// A batch-1 Q query (or a shield call) of the AUV agent while another thread runs gradient
// steps on it (with_training) or not.
void BM_QueryDuringTraining(benchmark::State &state, bool with_training, bool shield) {
    cac_agent *agent = make_agent(state, 17, 1, full_options(kAuv, 1));
    if (!agent) return;
    if (!fill_replay(state, agent, 17, 1, kTransitions) ||
        cac_agent_set_stage(agent, 2) != CAC_OK) {
        if (!state.error_occurred()) state.SkipWithError(cac_last_error());
        cac_agent_destroy(agent);
        return;
    }
    std::atomic<bool> stop{false};
    std::thread trainer;
    if (with_training)
        trainer = std::thread([&] {
            while (!stop.load()) cac_agent_update(agent, 1);
        });
    const QueryInputs in(16, 17, 1);
    size_t r = 0;
    for (auto _ : state) {
        const float *obs = &in.obs[r * 17];
        cac_status st;
        if (shield) {
            float action;
            cac_shield_info info;
            st = cac_shield(agent, obs, 17, &in.act[r], 1, &action, &info);
            benchmark::DoNotOptimize(action);
        } else {
            cac_safety out;
            st = cac_query_safety(agent, obs, 17, &in.act[r], 1, &out);
            benchmark::DoNotOptimize(out);
        }
        if (st != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
        r = (r + 1) % 16;
    }
    stop.store(true);
    if (trainer.joinable()) trainer.join();
    cac_agent_destroy(agent);
}

// Loading an exported AUV certificate file (cac_agent_export) and its size.
void BM_ExportLoad(benchmark::State &state) {
    cac_agent *agent = make_agent(state, 17, 1, full_options(kAuv, 1));
    if (!agent) return;
    const std::string path = "bench_export.cac";
    if (cac_agent_export(agent, path.c_str()) != CAC_OK) {
        state.SkipWithError(cac_last_error());
        cac_agent_destroy(agent);
        return;
    }
    for (auto _ : state) {
        cac_agent *loaded = nullptr;
        if (cac_agent_load(path.c_str(), &loaded) != CAC_OK) {
            state.SkipWithError(cac_last_error());
            break;
        }
        cac_agent_destroy(loaded);
    }
    if (FILE *f = std::fopen(path.c_str(), "rb")) {
        std::fseek(f, 0, SEEK_END);
        state.counters["file_bytes"] = double(std::ftell(f));
        std::fclose(f);
    }
    std::remove(path.c_str());
    cac_agent_destroy(agent);
}

void register_safety_runtime() {
    benchmark::RegisterBenchmark("BM_PublishCost/auv/every_step", BM_PublishCost, int64_t(1))
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark("BM_PublishCost/auv/never", BM_PublishCost, int64_t(1) << 40)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    for (const bool shield : {false, true})
        for (const bool training : {false, true})
            benchmark::RegisterBenchmark(
                (std::string("BM_QueryDuringTraining/auv/") + (shield ? "shield" : "Q") +
                 (training ? "/training" : "/idle"))
                    .c_str(),
                BM_QueryDuringTraining, training, shield)
                ->Unit(benchmark::kMicrosecond)
                ->UseRealTime();
    benchmark::RegisterBenchmark("BM_ExportLoad/auv", BM_ExportLoad)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
}

void register_all() {
    register_safety_runtime();
    for (const StepShape &s : kStepShapes) {
        const std::string name = "BM_GradientStep/" + std::string(s.name) + "/" +
                                 std::to_string(s.stage) + "/" + std::to_string(s.threads);
        benchmark::RegisterBenchmark(name.c_str(), BM_GradientStep, s)->Unit(s.unit)->UseRealTime();
    }
    for (const QueryShape &s : kQueryShapes) {
        for (const bool with_action : {true, false}) {
            const std::string kind = with_action ? "Q" : "V";
            benchmark::RegisterBenchmark(
                ("BM_QuerySafety/" + std::string(s.name) + "/" + kind).c_str(), BM_QuerySafety, s,
                with_action)
                ->Unit(benchmark::kMicrosecond)
                ->UseRealTime();
            benchmark::RegisterBenchmark(("BM_QuerySafetyBatch/" + std::string(s.name) + "/" +
                                          kind + "/" + std::to_string(kBatchRows))
                                             .c_str(),
                                         BM_QuerySafetyBatch, s, with_action)
                ->Unit(benchmark::kMicrosecond)
                ->UseRealTime();
        }
    }
}

}  // namespace

int main(int argc, char **argv) {
    const char *coretype = std::getenv("OPENBLAS_CORETYPE");
    const char *l2 = std::getenv("OPENBLAS_L2_SIZE");
    benchmark::AddCustomContext("cac_version", cac_version_string());
    benchmark::AddCustomContext("OPENBLAS_CORETYPE", coretype ? coretype : "(unset)");
    benchmark::AddCustomContext("OPENBLAS_L2_SIZE", l2 ? l2 : "(unset)");
    register_all();
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
