// The arrays the kernels stream through start on a cache line (core/common/aligned.h), whatever
// their size: small ones from the heap, large ones (past malloc's mmap threshold) included.
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>

#include "core/common/aligned.h"
#include "core/nn/mlp.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

bool on_a_line(const void *p) {
    return reinterpret_cast<uintptr_t>(p) % 64 == 0;
}

TEST(Aligned, FloatsStartOnACacheLineAtEverySize) {
    for (size_t n : {1u, 3u, 15u, 17u, 1000u, 65536u, 300000u, 2000000u}) {
        Floats a(n, 1.0f);
        EXPECT_TRUE(on_a_line(a.data())) << n;
        a.resize(3 * n + 5);  // a reallocation keeps it
        EXPECT_TRUE(on_a_line(a.data())) << n;
        Halves h(n);
        EXPECT_TRUE(on_a_line(h.data())) << n;
    }
}

TEST(Aligned, WorkspacesStartOnACacheLine) {
    const MlpLayout layout({17, 256, 256, 1});
    const MlpWorkspace ws(layout, 256);
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(on_a_line(ws.act(i))) << "activation " << i;
    EXPECT_TRUE(on_a_line(ws.input_grad()));
}

TEST(Aligned, AnAgentsWeightsStartOnACacheLine) {
    const char *options = "actor_hidden=64,64;critic_hidden=256,256;query_precision=half";
    Agent a(17, 2, parse_agent_config(options, 17, 2), 3);
    EXPECT_TRUE(on_a_line(a.actor_params().data()));
    for (const TwinCritic *c : {&a.safety_critic(), &a.navigation_critic()})
        for (int k = 0; k < 2; ++k) {
            EXPECT_TRUE(on_a_line(c->params[k].data())) << "twin " << k;
            EXPECT_TRUE(on_a_line(c->target[k].data())) << "twin " << k;
            EXPECT_TRUE(on_a_line(c->grad[k].data())) << "twin " << k;
        }
    EXPECT_TRUE(on_a_line(a.safety_critic().half[0].data()));
}

}  // namespace
}  // namespace cac
