// The agent keys left at auto take what the environment knows of itself at the first
// cac_train (core/loop/trainer.cpp): obs_scale, lyapunov_power, unsafe_terminal_lyapunov,
// lr_actor_stage2_decay and stage2_gate.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/common/serialize.h"
#include "core/loop/trainer.h"
#include "core/rl/agent.h"
#include "core/rl/agent_options.h"
#include "sim/cartpole.h"
#include "sim/registry.h"

namespace cac {
namespace {

const char *kTiny = "actor_hidden=8;critic_hidden=8;batch=8;warmup=100";

std::unique_ptr<Agent> make_agent(const std::string &options) {
    return std::make_unique<Agent>(4, 1, parse_agent_config(options.c_str(), 4, 1), 3);
}

void train_a_little(Agent &a, const char *env_options = "") {
    auto env = sim::make_builtin("cartpole", env_options, 5);
    train(a, *env, 1, 20, nullptr, nullptr);
}

// The cart-pole's scale stretches the angle's safe range to the position's, and its largest
// Lyapunov value is at the wall farther from the target, for any thresholds.
TEST(EnvDefaults, CartPoleKnowsItsScalesFromItsThresholds) {
    for (double x_max : {2.4, 3.0}) {
        Options o(("x_threshold=" + format_double(x_max) + ";theta_threshold_deg=10").c_str());
        const sim::CartPole env(sim::cartpole_params(o));
        const std::vector<double> s = env.observation_scale();
        ASSERT_EQ(s.size(), 4u);
        EXPECT_DOUBLE_EQ(s[2] * (10 * M_PI / 180), x_max);
        EXPECT_EQ(s[0], 1.0);
        EXPECT_DOUBLE_EQ(env.max_safe_lyapunov(), (x_max + 2) * (x_max + 2));
    }
}

TEST(EnvDefaults, FirstTrainingResolvesAutoIntoTheOptions) {
    auto a = make_agent(kTiny);
    EXPECT_TRUE(a->config().obs_scale_auto);
    EXPECT_TRUE(a->config().obs_scale.empty());
    train_a_little(*a);
    const AgentConfig &c = a->config();
    EXPECT_FALSE(c.obs_scale_auto || c.unsafe_terminal_lyapunov_auto);
    ASSERT_EQ(c.obs_scale.size(), 4u);
    EXPECT_NEAR(c.obs_scale[2], 2.4 / (12 * M_PI / 180), 1e-12);
    EXPECT_NEAR(c.unsafe_terminal_lyapunov, 4.4 * 4.4, 1e-12);
    // The resolved values are in the text that checkpoints keep, and stay after a reload
    // and a training call on an environment with other bounds.
    EXPECT_EQ(c.canonical.find("obs_scale=auto"), std::string::npos);
    std::vector<uint8_t> file;
    a->save(file);
    auto b = Agent::load_file(file);
    EXPECT_EQ(b->config().obs_scale, c.obs_scale);
    train_a_little(*b, "x_threshold=3");
    EXPECT_EQ(b->config().obs_scale, c.obs_scale);
}

TEST(EnvDefaults, ExplicitValuesAndDataFromElsewhereAreKept) {
    auto a = make_agent(std::string(kTiny) + ";obs_scale=1,2,3,4;unsafe_terminal_lyapunov=-1");
    train_a_little(*a);
    EXPECT_EQ(a->config().obs_scale, (std::vector<double>{1, 2, 3, 4}));
    EXPECT_EQ(a->config().unsafe_terminal_lyapunov, -1.0);
    auto n = make_agent(std::string(kTiny) + ";obs_scale=none");
    train_a_little(*n);
    EXPECT_TRUE(n->config().obs_scale.empty());
    // A host that pushes its own transitions first: no environment, so no scale, ever.
    auto p = make_agent(kTiny);
    const float o[4] = {0, 0, 0, 0}, act[1] = {0}, h[2] = {1, 1};
    p->observe(Transition{o, act, o, h, h, 2, 1.0f, 1.0f, false});
    EXPECT_TRUE(p->config().obs_scale.empty());
    EXPECT_FALSE(p->config().obs_scale_auto);
    train_a_little(*p);
    EXPECT_TRUE(p->config().obs_scale.empty());
}

// The cart-pole's navigation rewards see the distance to the target (l^0.5); auv_pool keeps
// the paper's quadratic l. The rewards stored in the buffer are those of the resolved power:
// r2 = -max(l'^p + (beta0 - 1) l^p, 0) recomputed here from the stored l.
TEST(EnvDefaults, LyapunovPowerComesFromTheEnvironment) {
    auto a = make_agent(kTiny);
    EXPECT_TRUE(a->config().lyapunov_power_auto);
    train_a_little(*a);
    EXPECT_FALSE(a->config().lyapunov_power_auto);
    EXPECT_EQ(a->config().lyapunov_power, 0.5);
    EXPECT_NE(a->config().canonical.find("lyapunov_power=0.5"), std::string::npos);
    EXPECT_NEAR(a->config().navigation_lyapunov(16.0), 4.0, 1e-12);

    auto u = std::make_unique<Agent>(17, 1, parse_agent_config(kTiny, 17, 1), 3);
    auto pool = sim::make_builtin("auv_pool", "", 5);
    train(*u, *pool, 1, 20, nullptr, nullptr);
    EXPECT_EQ(u->config().lyapunov_power, 1.0);

    // An explicit power stays; data from elsewhere first: the paper's l.
    auto e = make_agent(std::string(kTiny) + ";lyapunov_power=2");
    train_a_little(*e);
    EXPECT_EQ(e->config().lyapunov_power, 2.0);
    auto p = make_agent(kTiny);
    const float o[4] = {0, 0, 0, 0}, act[1] = {0}, h[2] = {1, 1};
    p->observe(Transition{o, act, o, h, h, 2, 9.0f, 4.0f, false});
    train_a_little(*p);
    EXPECT_EQ(p->config().lyapunov_power, 1.0);
}

// The cart-pole's stage-2 rate falls to 0 over Table I's 200k stage-2 steps; auv_pool keeps
// the paper's constant rate, and so does an agent whose data came from elsewhere first. The
// resolved schedule is what stage 2 then uses.
TEST(EnvDefaults, StageTwoRateScheduleComesFromTheEnvironment) {
    auto a = make_agent(kTiny);
    EXPECT_TRUE(a->config().lr_actor_stage2_decay_auto);
    EXPECT_EQ(a->config().lr_actor_stage2_decay, 0);
    train_a_little(*a);
    EXPECT_FALSE(a->config().lr_actor_stage2_decay_auto);
    EXPECT_EQ(a->config().lr_actor_stage2_decay, 200000);
    EXPECT_NE(a->config().canonical.find("lr_actor_stage2_decay=200000;"), std::string::npos);
    EXPECT_DOUBLE_EQ(a->config().stage2_actor_rate(50000), 0.75 * 3e-4);
    EXPECT_EQ(a->config().stage2_actor_rate(200000), 0.0);
    std::vector<uint8_t> file;
    a->save(file);
    EXPECT_EQ(Agent::load_file(file)->config().lr_actor_stage2_decay, 200000);

    auto u = std::make_unique<Agent>(17, 1, parse_agent_config(kTiny, 17, 1), 3);
    auto pool = sim::make_builtin("auv_pool", "", 5);
    train(*u, *pool, 1, 20, nullptr, nullptr);
    EXPECT_FALSE(u->config().lr_actor_stage2_decay_auto);
    EXPECT_EQ(u->config().lr_actor_stage2_decay, 0);
    EXPECT_EQ(u->config().stage2_actor_rate(50000), 3e-4);

    // An explicit schedule stays, 0 included; set back to auto on a live agent, the next
    // training call takes the environment's again.
    for (const char *given : {"lr_actor_stage2_decay=0", "lr_actor_stage2_decay=5000"}) {
        auto e = make_agent(std::string(kTiny) + ";" + given);
        train_a_little(*e);
        EXPECT_EQ(e->config().lr_actor_stage2_decay, std::stoll(std::string(given).substr(22)));
        e->set_options("lr_actor_stage2_decay=auto");
        EXPECT_TRUE(e->config().lr_actor_stage2_decay_auto);
        train_a_little(*e);
        EXPECT_EQ(e->config().lr_actor_stage2_decay, 200000) << given;
    }
    auto p = make_agent(kTiny);
    const float o[4] = {0, 0, 0, 0}, act[1] = {0}, h[2] = {1, 1};
    p->observe(Transition{o, act, o, h, h, 2, 9.0f, 4.0f, false});
    EXPECT_FALSE(p->config().lr_actor_stage2_decay_auto);
    EXPECT_EQ(p->config().lr_actor_stage2_decay, 0);
}

TEST(EnvDefaults, StageTwoGateComesFromTheEnvironment) {
    auto a = make_agent(kTiny);
    EXPECT_TRUE(a->config().stage2_gate_auto);
    EXPECT_EQ(a->config().stage2_gate, 0);
    train_a_little(*a);
    EXPECT_FALSE(a->config().stage2_gate_auto);
    EXPECT_EQ(a->config().stage2_gate, 50);
    EXPECT_EQ(a->config().stage2_gate_every, 2000);
    EXPECT_NE(a->config().canonical.find("stage2_gate=50;"), std::string::npos);
    std::vector<uint8_t> file;
    a->save(file);
    EXPECT_EQ(Agent::load_file(file)->config().stage2_gate, 50);

    auto u = std::make_unique<Agent>(17, 1, parse_agent_config(kTiny, 17, 1), 3);
    auto pool = sim::make_builtin("auv_pool", "", 5);
    train(*u, *pool, 1, 20, nullptr, nullptr);
    EXPECT_EQ(u->config().stage2_gate, 0);

    // A fresh agent sent straight into stage 2 tests with the environment's gate: the first
    // call's own gate, not one resolved by an earlier call.
    auto d = make_agent(kTiny);
    auto cart = sim::make_builtin("cartpole", "max_steps=20", 5);
    train(*d, *cart, 2, 30, nullptr, nullptr);
    EXPECT_EQ(d->gate_counters().tests, 1u);

    // An explicit value stays; auto set again on a live agent resolves at the next call.
    auto e = make_agent(std::string(kTiny) + ";stage2_gate=0");
    train_a_little(*e);
    EXPECT_EQ(e->config().stage2_gate, 0);
    e->set_options("stage2_gate=auto;stage2_gate_every=500");
    train_a_little(*e);
    EXPECT_EQ(e->config().stage2_gate, 50);
    EXPECT_EQ(e->config().stage2_gate_every, 500);
    // Files of formats before the key trained without a gate.
    EXPECT_NE(migrate_agent_options("gamma=0.99", 3).find("stage2_gate=0"), std::string::npos);
}

TEST(EnvDefaults, BadValuesNameTheKey) {
    for (const char *bad :
         {"obs_scale=1,2", "obs_scale=fast", "unsafe_terminal_lyapunov=-3",
          "unsafe_terminal_lyapunov=soon", "lyapunov_power=0", "lyapunov_power=5",
          "lyapunov_power=sqrt", "lr_actor_stage2_decay=soon", "lr_actor_stage2_decay=-1",
          "lr_actor_stage2_decay=1.5", "stage2_gate=-1", "stage2_gate=5000", "stage2_gate=many",
          "stage2_gate_every=0"}) {
        try {
            parse_agent_config(bad, 4, 1);
            ADD_FAILURE() << bad << " was accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
            const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
            EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace cac
