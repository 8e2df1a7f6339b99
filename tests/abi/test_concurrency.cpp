// Safety queries are const and reentrant: many threads querying one agent at once get
// exactly the answers a single thread gets.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "cac/cac.h"

namespace {
#ifndef NTHREADS
#define NTHREADS 4
#endif

// The AUV networks in both query precisions (auto is half at 3x256 in vector builds).
class Concurrency : public ::testing::TestWithParam<const char *> {};

TEST_P(Concurrency, ParallelQueriesMatchSerialOnes) {
    cac_agent *agent = nullptr;
    const std::string options =
        std::string("critic_hidden=256,256,256;actor_hidden=256,256;query_precision=") + GetParam();
    ASSERT_EQ(cac_agent_create(17, 1, options.c_str(), 3, &agent), CAC_OK);
    const int rows = 200;
    std::vector<float> obs(rows * 17), act(rows);
    for (int i = 0; i < rows * 17; ++i) obs[i] = std::sin(0.37f * i);
    for (int i = 0; i < rows; ++i) act[i] = std::cos(0.11f * i);
    std::vector<cac_safety> ref_v(rows), ref_q(rows);
    for (int i = 0; i < rows; ++i) {
        ASSERT_EQ(cac_query_safety(agent, &obs[i * 17], 17, nullptr, 0, &ref_v[i]), CAC_OK);
        ASSERT_EQ(cac_query_safety(agent, &obs[i * 17], 17, &act[i], 1, &ref_q[i]), CAC_OK);
    }
    // Batched answers (matrix-matrix products) equal single ones up to float rounding.
    std::vector<cac_safety> ref_batch(rows);
    ASSERT_EQ(cac_query_safety_batch(agent, rows, obs.data(), 17, act.data(), 1, ref_batch.data()),
              CAC_OK);
    for (int i = 0; i < rows; ++i) EXPECT_NEAR(ref_batch[i].value, ref_q[i].value, 1e-4);
    // Threads mixing single and batched queries (matrix-vector and matrix-matrix products).
    std::vector<int> mismatches(4, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < NTHREADS; ++t)
        threads.emplace_back([&, t] {
            std::vector<cac_safety> batch(rows);
            for (int rep = 0; rep < 20; ++rep) {
                for (int i = 0; i < rows; ++i) {
                    cac_safety v, q;
                    if (cac_query_safety(agent, &obs[i * 17], 17, nullptr, 0, &v) != CAC_OK ||
                        cac_query_safety(agent, &obs[i * 17], 17, &act[i], 1, &q) != CAC_OK ||
                        v.value != ref_v[i].value || q.value != ref_q[i].value)
                        ++mismatches[t];
                }
                if (cac_query_safety_batch(agent, rows, obs.data(), 17, act.data(), 1,
                                           batch.data()) != CAC_OK)
                    ++mismatches[t];
                for (int i = 0; i < rows; ++i)
                    if (batch[i].value != ref_batch[i].value) ++mismatches[t];
            }
        });
    for (auto &th : threads) th.join();
    for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
    cac_agent_destroy(agent);
}

INSTANTIATE_TEST_SUITE_P(Precision, Concurrency, ::testing::Values("float", "half"));

// cac_train on one thread while two others query and shield the same agent through the
// public header: every call succeeds, every answer is finite and in range, and after training
// the answers are those of the trained weights (a snapshot published at its end).
TEST(ConcurrentTraining, QueriesAndShieldRunWhileCacTrainRuns) {
    cac_agent *agent = nullptr;
    cac_env *env = nullptr;
    ASSERT_EQ(cac_agent_create(4, 1, "actor_hidden=32,32;critic_hidden=32,32;warmup=200;batch=64",
                               5, &agent),
              CAC_OK);
    ASSERT_EQ(cac_env_create("cartpole", nullptr, 5, &env), CAC_OK);
    std::atomic<bool> done{false};
    std::atomic<long> calls{0}, bad{0};
    std::vector<std::thread> readers;
    for (int r = 0; r < 2; ++r)
        readers.emplace_back([&, r] {
            const float obs[4] = {0.1f * float(r), 0.0f, 0.02f, 0.0f}, nominal = 1.0f;
            while (!done.load()) {
                cac_safety s;
                float action;
                cac_shield_info info;
                if (cac_query_safety(agent, obs, 4, nullptr, 0, &s) != CAC_OK ||
                    !std::isfinite(s.value) || s.certificate < 0 || s.certificate > 1)
                    ++bad;
                if (cac_shield(agent, obs, 4, &nominal, 1, &action, &info) != CAC_OK ||
                    !(action >= -1 && action <= 1))
                    ++bad;
                ++calls;
            }
        });
    ASSERT_EQ(cac_train(agent, env, 1, 3000, nullptr, nullptr), CAC_OK);
    done.store(true);
    for (auto &t : readers) t.join();
    EXPECT_EQ(bad.load(), 0);
    EXPECT_GT(calls.load(), 100);
    // The snapshot after training is the agent's final weights: a saved and reloaded copy
    // (which publishes what it read) answers the same.
    const char *path = "concurrent_training.cac";
    ASSERT_EQ(cac_agent_save(agent, path), CAC_OK);
    cac_agent *copy = nullptr;
    ASSERT_EQ(cac_agent_load(path, &copy), CAC_OK);
    const float obs[4] = {0.3f, 0.1f, -0.05f, 0.2f};
    cac_safety a, b;
    ASSERT_EQ(cac_query_safety(agent, obs, 4, nullptr, 0, &a), CAC_OK);
    ASSERT_EQ(cac_query_safety(copy, obs, 4, nullptr, 0, &b), CAC_OK);
    EXPECT_EQ(a.value, b.value);
    std::remove(path);
    cac_agent_destroy(copy);
    cac_agent_destroy(agent);
    cac_env_destroy(env);
}

}  // namespace
