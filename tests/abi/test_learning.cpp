// Learning through the public API with fixed seeds: a stage-1 run on an easier cart-pole
// (smaller reset region, shorter episodes) must reach a safe rate that an untrained agent
// does not, its certificate must grow, and a short stage 2 must keep most of that safety
// (with the example's pricing of unsafe endings and its navigation rewards, without which
// stage 2 gives much of it away). Seconds, not minutes: the full experiment is
// examples/train_cartpole.
//
// How many stage-1 steps: after 12000 steps few seeds of this run reach the 0.8 safe rate,
// so the threshold would hold only by luck and a change of rounding could break it; after
// 36000 steps half of them or more do, and this one clears it with a margin on the native
// build and on a -DCAC_MARCH=x86-64-v3 build (Eigen's product, scalar libm), in stage 1 and
// after stage 2 alike.
#include <gtest/gtest.h>

#include "cac/cac.h"

namespace {

const char *kEnv = "reset_scale=0.5;max_steps=200";
const char *kAgent =
    "actor_hidden=32,32;critic_hidden=32,32;batch=64;warmup=500;obs_scale=1,1,10,1;unsafe_terminal_"
    "lyapunov=20;lyapunov_power=0.5;lr_actor_stage2_decay=4000";

cac_eval_result evaluate(cac_agent *agent, uint64_t seed, uint32_t episodes) {
    cac_env *env = nullptr;
    EXPECT_EQ(cac_env_create("cartpole", kEnv, seed, &env), CAC_OK);
    cac_eval_result r{};
    EXPECT_EQ(cac_evaluate(agent, env, episodes, &r), CAC_OK) << cac_last_error();
    cac_env_destroy(env);
    return r;
}

TEST(Learning, StageOneReachesASafeRateOnCartpole) {
    cac_env *env = nullptr;
    cac_agent *agent = nullptr;
    ASSERT_EQ(cac_env_create("cartpole", kEnv, 11, &env), CAC_OK);
    ASSERT_EQ(cac_agent_create(4, 1, kAgent, 11, &agent), CAC_OK);
    const cac_eval_result before = evaluate(agent, 99, 50);
    ASSERT_EQ(cac_train(agent, env, 1, 36000, nullptr, nullptr), CAC_OK) << cac_last_error();
    const cac_eval_result after = evaluate(agent, 99, 50);
    std::printf("safe rate untrained %.2f, after 36000 steps %.2f; initial certificate %.3f\n",
                before.safe_rate, after.safe_rate, after.mean_initial_certificate);
    EXPECT_LE(before.safe_rate, 0.3);
    EXPECT_GE(after.safe_rate, 0.8);
    EXPECT_GT(after.mean_initial_certificate, before.mean_initial_certificate);
    // A short stage 2 (navigation under the restriction) keeps the policy safe.
    ASSERT_EQ(cac_train(agent, env, 2, 4000, nullptr, nullptr), CAC_OK) << cac_last_error();
    cac_train_stats stats{};
    ASSERT_EQ(cac_agent_stats(agent, &stats), CAC_OK);
    const cac_eval_result stage2 = evaluate(agent, 99, 50);
    std::printf("after 4000 stage-2 steps: safe rate %.2f; restricted steps %llu of %llu\n",
                stage2.safe_rate, (unsigned long long)stats.restrict_projected,
                (unsigned long long)(stats.restrict_projected + stats.restrict_unconstrained +
                                     stats.restrict_fallback));
    EXPECT_GE(stage2.safe_rate, 0.7);
    EXPECT_EQ(stats.restrict_projected + stats.restrict_unconstrained + stats.restrict_fallback,
              4000u);
    cac_agent_destroy(agent);
    cac_env_destroy(env);
}

}  // namespace
