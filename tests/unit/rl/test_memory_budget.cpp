// The memory an agent's options imply is known before it is taken: the estimate is close to
// what creation allocates, and options that imply more than the host allows fail with NOMEM
// before allocating.
#include <gtest/gtest.h>
#include <malloc.h>

#include <string>

#include "core/common/error.h"
#include "core/rl/agent.h"
#include "core/rl/memory_budget.h"

namespace cac {
namespace {

uint64_t heap_in_use() {
    const struct mallinfo2 m = mallinfo2();
    return uint64_t(m.uordblks) + uint64_t(m.hblkhd);
}

TEST(MemoryBudget, EstimateIsCloseToWhatCreationAllocates) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "AddressSanitizer's allocator is not malloc's: mallinfo2 does not see it";
#endif
    for (const char *options : {"", "critic_hidden=256,256,256;actor_hidden=256,256",
                                "batch=1024;critic_hidden=512,512", "reward=tradeoff:0.5"}) {
        const AgentConfig c = parse_agent_config(options, 17, 1);
        const uint64_t before = heap_in_use();
        auto a = std::make_unique<Agent>(17, 1, c, 1);
        const double used = double(heap_in_use() - before),
                     est = double(agent_bytes(17, 1, c, false));
        EXPECT_GT(est, 0.7 * used) << options << ": used " << used << ", estimated " << est;
        EXPECT_LT(est, 1.5 * used) << options << ": used " << used << ", estimated " << est;
    }
}

TEST(MemoryBudget, OptionsBeyondTheHostFailBeforeAllocating) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "AddressSanitizer's allocator is not malloc's: mallinfo2 does not see it";
#endif
    // 65536 samples through 4096-wide critics: tens of GB of workspace.
    const AgentConfig c =
        parse_agent_config("batch=65536;buffer=70000;critic_hidden=4096,4096,4096,4096", 8, 1);
    ASSERT_GT(agent_bytes(8, 1, c, false), memory_allowed());
    const uint64_t before = heap_in_use();
    try {
        Agent a(8, 1, c, 1);
        ADD_FAILURE() << "created";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_NOMEM);
        EXPECT_NE(std::string(e.what()).find("batch=65536"), std::string::npos) << e.what();
    }
    EXPECT_LT(heap_in_use() - before, uint64_t(1) << 20) << "allocated before refusing";
}

}  // namespace
}  // namespace cac
