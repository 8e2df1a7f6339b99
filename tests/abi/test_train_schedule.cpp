// How many gradient steps cac_train takes: updates_per_step after every steps_per_update-th
// environment step of the agent's life, once the warm-up is over; both keys are checked and
// can change on a live agent.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "cac/cac.h"

namespace {

const char *kAgent = "actor_hidden=8;critic_hidden=8;batch=8;warmup=10";

struct Trainee {
    cac_agent *agent = nullptr;
    cac_env *env = nullptr;
    explicit Trainee(const std::string &options) {
        EXPECT_EQ(cac_env_create("cartpole", "", 3, &env), CAC_OK);
        EXPECT_EQ(cac_agent_create(4, 1, options.c_str(), 5, &agent), CAC_OK) << cac_last_error();
    }
    ~Trainee() {
        cac_agent_destroy(agent);
        cac_env_destroy(env);
    }
    cac_train_stats train(uint64_t steps) {
        EXPECT_EQ(cac_train(agent, env, 1, steps, nullptr, nullptr), CAC_OK) << cac_last_error();
        cac_train_stats st{};
        EXPECT_EQ(cac_agent_stats(agent, &st), CAC_OK);
        return st;
    }
};

// Environment steps t = 1..n with t >= warmup and t % every == 0.
uint64_t update_points(uint64_t n, uint64_t warmup, uint64_t every) {
    uint64_t count = 0;
    for (uint64_t t = 1; t <= n; ++t) count += t >= warmup && t % every == 0;
    return count;
}

TEST(TrainSchedule, DefaultIsOneGradientStepPerEnvironmentStep) {
    Trainee r(kAgent);
    const cac_train_stats st = r.train(100);
    EXPECT_EQ(st.env_steps, 100u);
    EXPECT_EQ(st.gradient_steps, update_points(100, 10, 1));
}

TEST(TrainSchedule, StepsPerUpdateSpacesTheUpdatesOverTheAgentsLife) {
    Trainee r(std::string(kAgent) + ";steps_per_update=4;updates_per_step=2");
    cac_train_stats st = r.train(101);
    EXPECT_EQ(st.gradient_steps, 2 * update_points(101, 10, 4));
    // A second call counts on from step 101, not from zero.
    st = r.train(50);
    EXPECT_EQ(st.env_steps, 151u);
    EXPECT_EQ(st.gradient_steps, 2 * update_points(151, 10, 4));
}

TEST(TrainSchedule, StepsPerUpdateChangesOnALiveAgentAndIsSaved) {
    Trainee r(kAgent);
    r.train(40);
    ASSERT_EQ(cac_agent_set_options(r.agent, "steps_per_update=5"), CAC_OK) << cac_last_error();
    const cac_train_stats st = r.train(60);
    EXPECT_EQ(st.gradient_steps,
              update_points(40, 10, 1) + (update_points(100, 10, 5) - update_points(40, 10, 5)));
    const char *path = "test_train_schedule.cac";
    ASSERT_EQ(cac_agent_save(r.agent, path), CAC_OK);
    cac_agent *loaded = nullptr;
    ASSERT_EQ(cac_agent_load(path, &loaded), CAC_OK) << cac_last_error();
    EXPECT_EQ(cac_train(loaded, r.env, 1, 10, nullptr, nullptr), CAC_OK);
    cac_train_stats after{};
    EXPECT_EQ(cac_agent_stats(loaded, &after), CAC_OK);
    EXPECT_EQ(after.gradient_steps, st.gradient_steps + 2);  // steps 105 and 110
    cac_agent_destroy(loaded);
    std::remove(path);
}

TEST(TrainSchedule, BadValuesNameTheKeyAndChangeNothing) {
    for (const char *bad : {"steps_per_update=0", "steps_per_update=1001", "steps_per_update=x"}) {
        cac_agent *agent = nullptr;
        EXPECT_EQ(cac_agent_create(4, 1, bad, 5, &agent), CAC_ERR_INVALID_ARG) << bad;
        EXPECT_EQ(agent, nullptr);
        EXPECT_NE(std::string(cac_last_error()).find("steps_per_update"), std::string::npos)
            << cac_last_error();
    }
    Trainee r(kAgent);
    EXPECT_EQ(cac_agent_set_options(r.agent, "steps_per_update=0"), CAC_ERR_INVALID_ARG);
    EXPECT_NE(std::string(cac_last_error()).find("steps_per_update"), std::string::npos);
    const cac_train_stats st = r.train(30);
    EXPECT_EQ(st.gradient_steps, update_points(30, 10, 1));  // still every step
}

}  // namespace
