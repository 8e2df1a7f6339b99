// Queries while training runs (core/rl/weight_board.h): threads querying and shielding one agent
// while another thread takes gradient steps on it only ever see answers of a published
// snapshot, never a mix of two; publication leaves a snapshot equal to the agent's weights.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "core/common/rng.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

constexpr int kObs = 5, kAct = 1;

std::unique_ptr<Agent> agent_with_data(const char *options) {
    auto a = std::make_unique<Agent>(kObs, kAct, parse_agent_config(options, kObs, kAct), 2);
    Rng rng(4);
    for (int i = 0; i < 300; ++i) {
        float o[kObs], o2[kObs], act[kAct], h[1], h2[1];
        for (auto &v : o) v = float(rng.uniform(-1, 1));
        act[0] = float(rng.uniform(-1, 1));
        for (int k = 0; k < kObs; ++k) o2[k] = o[k] + 0.05f * act[0];
        h[0] = 1 - o[0] * o[0];
        h2[0] = 1 - o2[0] * o2[0];
        a->observe(Transition{o, act, o2, h, h2, 1, 0.0f, 0.0f, false});
    }
    return a;
}

// The bits of one answer, as one key: Q1 at two inputs in one batch call (one snapshot).
std::pair<uint64_t, uint64_t> answer(const Agent &a, const float *obs, const float *act) {
    float two_obs[2 * kObs], two_act[2] = {act[0], -act[0]};
    std::memcpy(two_obs, obs, sizeof(float) * kObs);
    std::memcpy(two_obs + kObs, obs, sizeof(float) * kObs);
    Safety q[2];
    a.query_safety(2, two_obs, two_act, q);
    uint32_t b0, b1;
    std::memcpy(&b0, &q[0].value, 4);
    std::memcpy(&b1, &q[1].value, 4);
    return {b0, b1};
}

TEST(WeightBoard, QueriesDuringTrainingSeeOnlyPublishedSnapshots) {
    for (const char *options :
         {"actor_hidden=64,64;critic_hidden=64,64;batch=32;warmup=0;buffer=1000",
          "actor_hidden=64,64;critic_hidden=64,64;batch=32;warmup=0;buffer=1000;"
          "query_precision=half;publish_every=3"}) {
        auto a = agent_with_data(options);
        const float obs[kObs] = {0.1f, -0.2f, 0.3f, 0.05f, -0.4f}, act[kAct] = {0.25f};
        std::set<std::pair<uint64_t, uint64_t>> published;
        published.insert(answer(*a, obs, act));
        std::atomic<bool> done{false};
        std::vector<std::vector<std::pair<uint64_t, uint64_t>>> seen(2);
        std::vector<std::thread> readers;
        for (int r = 0; r < 2; ++r)
            readers.emplace_back([&, r] {
                float out[kAct];
                ShieldResult info;
                while (!done.load()) {
                    seen[r].push_back(answer(*a, obs, act));
                    a->shield(obs, act, out, &info);  // must not tear either (TSan build)
                }
            });
        // The trainer's own query after each step reads the newest snapshot: the set of its
        // answers is every snapshot the readers could have seen.
        for (int s = 0; s < 300; ++s) {
            a->gradient_step();
            published.insert(answer(*a, obs, act));
        }
        done.store(true);
        for (auto &t : readers) t.join();
        size_t total = 0;
        for (const auto &v : seen)
            for (const auto &ans : v) {
                ++total;
                ASSERT_TRUE(published.count(ans)) << options << ": an answer of no snapshot";
            }
        EXPECT_GT(total, 100u);
        EXPECT_GT(published.size(), 50u) << "training must have changed the answers";
        // After publish_now the snapshot is the agent's own weights: a round trip through the
        // board answers like a freshly published agent would.
        a->publish_now();
        const auto now = answer(*a, obs, act);
        a->publish_now();
        EXPECT_EQ(answer(*a, obs, act), now);
    }
}

}  // namespace
}  // namespace cac
