// cac_certify's progress: call_steps and call_steps_total count the current phase, so a
// host's rate and ETA hold for the rollouts and for the fit alike.
#include <gtest/gtest.h>

#include <vector>

#include "cac/cac.h"

namespace {

struct Seen {
    std::vector<cac_train_stats> rollout, fit;
};

int record(void *user, const cac_train_stats *s) {
    Seen *seen = static_cast<Seen *>(user);
    cac_train_stats copy = *s;
    (s->gradient_steps == 0 ? seen->rollout : seen->fit).push_back(copy);
    return 0;
}

TEST(CertifyProgress, EachPhaseCountsItsOwnSteps) {
    cac_env *env = nullptr;
    cac_agent *agent = nullptr;
    ASSERT_EQ(cac_env_create("cartpole", "", 4, &env), CAC_OK);
    ASSERT_EQ(
        cac_agent_create(4, 1, "actor_hidden=16;critic_hidden=16;batch=32;warmup=100", 4, &agent),
        CAC_OK)
        << cac_last_error();
    ASSERT_EQ(cac_train(agent, env, 1, 500, nullptr, nullptr), CAC_OK) << cac_last_error();
    Seen seen;
    ASSERT_EQ(cac_certify(agent, env, 30000, "gradient_steps=3000", record, &seen), CAC_OK)
        << cac_last_error();
    ASSERT_FALSE(seen.rollout.empty());
    ASSERT_EQ(seen.fit.size(), 3u);  // one report per 1000 fit steps
    for (const cac_train_stats &s : seen.rollout) {
        EXPECT_EQ(s.call_steps_total, 30000u);
        EXPECT_EQ(s.call_steps, s.env_steps);
    }
    for (size_t i = 0; i < seen.fit.size(); ++i) {
        EXPECT_EQ(seen.fit[i].call_steps_total, 3000u);
        EXPECT_EQ(seen.fit[i].call_steps, 1000u * (i + 1));
        EXPECT_EQ(seen.fit[i].gradient_steps, 1000u * (i + 1));
        EXPECT_GE(seen.fit[i].elapsed_seconds, seen.rollout.back().elapsed_seconds);
    }
    cac_agent_destroy(agent);
    cac_env_destroy(env);
}

}  // namespace
