// cac_train's stage-2 safety gate (core/loop/stage2_gate.h): an actor that keeps fewer test
// episodes safe than the last accepted one is put back to it, optimizer state included (and
// with stage2_gate_temperature=restore the entropy temperature), and the training episode
// goes on as if the tests had not run; with stage2_gate_floor=stage1 a call (or a redraw of
// its starts) never begins below the stage-1 actor.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/common/serialize.h"
#include "core/loop/stage2_gate.h"
#include "core/loop/trainer.h"
#include "core/rl/agent.h"
#include "sim/registry.h"

namespace cac {
namespace {

const char *kTiny = "actor_hidden=8;critic_hidden=8;batch=8;warmup=100";
// Short episodes from near the upright centre: a zero action stays safe for all 20 steps,
// a saturated push tips the pole over in about ten.
const char *kShortEpisodes = "max_steps=20;reset_scale=0.05";

std::unique_ptr<Agent> make_agent(const std::string &options) {
    return std::make_unique<Agent>(4, 1, parse_agent_config(options.c_str(), 4, 1), 3);
}

// Deterministic action tanh(mean) with the mean fixed at `mean` for every observation.
void set_constant_actor(Agent &a, float mean) {
    Floats &p = a.actor_params_for_test();
    std::fill(p.begin(), p.end(), 0.0f);
    const MlpLayout &l = a.actor_layout();
    p[l.bias_offset(l.layers() - 1)] = mean;  // output 0 is the mean, 1 the log std
}

// The mean set_constant_actor sets.
float constant_actor_mean(const Agent &a) {
    const MlpLayout &l = a.actor_layout();
    return a.actor_params()[l.bias_offset(l.layers() - 1)];
}

std::vector<double> state_of(const sim::Episode &env) {
    std::vector<double> s(env.state_size());
    env.get_state(s.data());
    return s;
}

bool same_actor(const ActorSnapshot &x, const ActorSnapshot &y) {
    return x.params == y.params && x.m == y.m && x.v == y.v && x.adam_steps == y.adam_steps;
}

bool same_temperature(const ActorSnapshot &x, const ActorSnapshot &y) {
    return x.log_alpha == y.log_alpha && x.alpha_m == y.alpha_m && x.alpha_v == y.alpha_v &&
           x.alpha_steps == y.alpha_steps;
}

bool same_snapshot(const ActorSnapshot &x, const ActorSnapshot &y) {
    return same_actor(x, y) && same_temperature(x, y);
}

// Some stage-2 training on an environment of its own, so that the stage-2 optimizer has
// moments to keep, with the gate's counters then zeroed.
void train_stage2_briefly(Agent &a) {
    auto warm = sim::make_builtin("cartpole", kShortEpisodes, 6);
    train(a, *warm, 2, 300, nullptr, nullptr);
    a.gate_counters() = GateCounters{};
}

struct GateSetup {
    std::unique_ptr<Agent> agent;
    std::unique_ptr<sim::Episode> env;
    std::vector<float> obs = std::vector<float>(4);

    explicit GateSetup(const std::string &agent_options = "stage2_gate=8",
                       const char *env_options = kShortEpisodes)
        : agent(make_agent(std::string(kTiny) + ";" + agent_options)),
          env(sim::make_builtin("cartpole", env_options, 5)) {
        train_stage2_briefly(*agent);
        env->reset(obs.data());
        float action = 0.0f, next[4];
        for (int k = 0; k < 3; ++k) env->step(&action, next);  // a training episode under way
        std::copy(next, next + 4, obs.begin());
    }
};

// A gate of 8 test episodes begun on the actor of constant mean `mean`.
Stage2Gate begun_gate(GateSetup &g, float mean) {
    set_constant_actor(*g.agent, mean);
    Stage2Gate gate(*g.agent, *g.env, 2, 8);
    gate.begin(g.obs.data());
    return gate;
}

TEST(Stage2Gate, PutsBackAnActorThatKeepsFewerEpisodesSafe) {
    GateSetup g;
    set_constant_actor(*g.agent, 0.0f);
    Stage2Gate gate(*g.agent, *g.env, 2, 8);
    ASSERT_TRUE(gate.active());
    EXPECT_EQ(gate.episodes(), 8u);
    const std::vector<double> training = state_of(*g.env);
    const std::vector<float> obs = g.obs;
    gate.begin(g.obs.data());
    EXPECT_EQ(gate.accepted_safe(), 8u);
    EXPECT_EQ(state_of(*g.env), training);
    EXPECT_EQ(g.obs, obs);

    ActorSnapshot accepted, now;
    g.agent->save_actor(accepted);
    g.agent->gradient_step();  // moves the optimizer's moments and step count
    set_constant_actor(*g.agent, 10.0f);
    g.agent->save_actor(now);
    ASSERT_FALSE(same_actor(now, accepted));
    ASSERT_FALSE(same_temperature(now, accepted));
    const ActorSnapshot trained = now;
    gate.check(g.obs.data());
    g.agent->save_actor(now);
    EXPECT_TRUE(same_actor(now, accepted));
    // By default the temperature keeps what training did to it.
    EXPECT_TRUE(same_temperature(now, trained));
    EXPECT_EQ(g.agent->gate_counters().tests, 1u);
    EXPECT_EQ(g.agent->gate_counters().rejections, 1u);
    EXPECT_EQ(gate.accepted_safe(), 8u);
    // The training episode goes on from where it was.
    EXPECT_EQ(state_of(*g.env), training);
    EXPECT_EQ(g.obs, obs);
    float action = 0.0f, next[4];
    EXPECT_NO_THROW(g.env->step(&action, next));
}

// stage2_gate_temperature=restore: the temperature and its optimizer go back with the actor;
// a gradient step moves them (the temperature is adaptive in stage 2 unless fixed).
TEST(Stage2Gate, PutsTheTemperatureBackWithTheActorWhenAsked) {
    GateSetup g("stage2_gate=8;stage2_gate_temperature=restore");
    Stage2Gate gate = begun_gate(g, 0.0f);
    ASSERT_EQ(gate.accepted_safe(), 8u);
    ActorSnapshot accepted, now;
    g.agent->save_actor(accepted);
    const double alpha = g.agent->alpha();
    g.agent->gradient_step();
    set_constant_actor(*g.agent, 10.0f);
    ASSERT_NE(g.agent->alpha(), alpha);
    gate.check(g.obs.data());
    EXPECT_EQ(g.agent->gate_counters().rejections, 1u);
    g.agent->save_actor(now);
    EXPECT_TRUE(same_snapshot(now, accepted));
    EXPECT_EQ(g.agent->alpha(), alpha);
    // An accepted actor keeps its temperature, and the next rejection puts that one back.
    g.agent->gradient_step();
    set_constant_actor(*g.agent, 0.0f);
    const double moved = g.agent->alpha();
    ASSERT_NE(moved, alpha);
    gate.check(g.obs.data());
    EXPECT_EQ(g.agent->gate_counters().rejections, 1u);
    EXPECT_EQ(g.agent->alpha(), moved);
    g.agent->gradient_step();
    set_constant_actor(*g.agent, 10.0f);
    ASSERT_NE(g.agent->alpha(), moved);
    gate.check(g.obs.data());
    EXPECT_EQ(g.agent->gate_counters().rejections, 2u);
    EXPECT_EQ(g.agent->alpha(), moved);
}

TEST(Stage2Gate, AcceptsAnActorAsSafeAndPutsBackToTheLatest) {
    GateSetup g;
    Stage2Gate gate = begun_gate(g, 0.0f);
    ASSERT_EQ(gate.accepted_safe(), 8u);
    set_constant_actor(*g.agent, 0.01f);  // a tenth of a newton: as safe over 20 steps
    ActorSnapshot second, now;
    g.agent->save_actor(second);
    gate.check(g.obs.data());
    g.agent->save_actor(now);
    EXPECT_TRUE(same_snapshot(now, second));
    EXPECT_EQ(g.agent->gate_counters().rejections, 0u);

    set_constant_actor(*g.agent, -10.0f);
    gate.check(g.obs.data());
    g.agent->save_actor(now);
    EXPECT_TRUE(same_snapshot(now, second));  // the latest accepted, not the first
    EXPECT_EQ(g.agent->gate_counters().tests, 2u);
    EXPECT_EQ(g.agent->gate_counters().rejections, 1u);
    // The counters are the agent's: a checkpoint keeps them, before the environment trained in
    // at the payload's end, and a file with more rejections than tests is refused.
    std::vector<uint8_t> file;
    g.agent->save(file);
    EXPECT_EQ(Agent::load_file(file)->gate_counters().rejections, 1u);
    const uint8_t *payload;
    size_t size;
    unwrap_file(kFileKindAgent, file, &payload, &size);
    std::vector<uint8_t> bad(payload, payload + size);
    const GateCounters more{2, 3};
    const size_t env_bytes = 8 + g.agent->trained_env().size();
    EXPECT_GT(env_bytes, 8u);  // trained: the environment is named
    std::memcpy(&bad[size - env_bytes - sizeof more], &more, sizeof more);
    try {
        Agent::load(bad.data(), bad.size());
        ADD_FAILURE() << "more rejections than tests loaded";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_FORMAT);
        EXPECT_NE(std::string(e.what()).find("rejections"), std::string::npos) << e.what();
    }
}

TEST(Stage2Gate, AnUnsafeStartAcceptsAnythingAndThenRatchets) {
    GateSetup g;
    Stage2Gate gate = begun_gate(g, 10.0f);
    EXPECT_EQ(gate.accepted_safe(), 0u);
    set_constant_actor(*g.agent, -10.0f);
    gate.check(g.obs.data());  // no worse: accepted
    EXPECT_EQ(g.agent->gate_counters().rejections, 0u);
    set_constant_actor(*g.agent, 0.0f);
    gate.check(g.obs.data());
    EXPECT_EQ(gate.accepted_safe(), 8u);
    set_constant_actor(*g.agent, 10.0f);
    gate.check(g.obs.data());
    EXPECT_EQ(g.agent->gate_counters().rejections, 1u);
    EXPECT_EQ(constant_actor_mean(*g.agent), 0.0f);
}

// Without gravity and with the pole allowed to 90 degrees a saturated push is safe but ends
// 0.7 from the centre, outside the target band; a zero action stays in it.
TEST(Stage2Gate, WithTheGoalRuleAsSafeButOffTheGoalIsPutBack) {
    const char *flat =
        "max_steps=20;reset_scale=0.05;gravity=0;theta_threshold_deg=90;"
        "target_x=0;target_tolerance=0.5";
    for (int goal_rule = 0; goal_rule < 2; ++goal_rule) {
        GateSetup g(std::string("stage2_gate=8;stage2_gate_goal=") + (goal_rule ? "1" : "0"), flat);
        Stage2Gate gate = begun_gate(g, 0.0f);
        ASSERT_EQ(gate.accepted_safe(), 8u);
        ASSERT_EQ(gate.accepted_goal(), 8u);
        set_constant_actor(*g.agent, 10.0f);
        gate.check(g.obs.data());
        EXPECT_EQ(g.agent->gate_counters().rejections, goal_rule ? 1u : 0u);
        EXPECT_EQ(gate.accepted_safe(), 8u);
        EXPECT_EQ(gate.accepted_goal(), goal_rule ? 8u : 0u);
    }
}

// stage2_gate_backtracks=N: the actor of mean 10 (a saturated push) fails from the accepted
// zero actor, and is tried again at means 5, 2.5, ...: the first that keeps every episode safe
// is kept, with the optimizer as training left it, and a gate without halvings accepts that
// mean but not the one before it, so the halving stopped at the first step that passes.
TEST(Stage2Gate, BacktracksTakeTheLongestHalvedStepThatPasses) {
    GateSetup g("stage2_gate=8;stage2_gate_backtracks=8");
    Stage2Gate gate = begun_gate(g, 0.0f);
    ASSERT_EQ(gate.accepted_safe(), 8u);
    g.agent->gradient_step();
    set_constant_actor(*g.agent, 10.0f);
    ActorSnapshot trained, now;
    g.agent->save_actor(trained);
    const std::vector<double> training = state_of(*g.env);
    const std::vector<float> obs = g.obs;
    gate.check(g.obs.data());
    const float kept = constant_actor_mean(*g.agent);
    int halvings = 1;
    while (halvings < 8 && 10.0f / float(1 << halvings) != kept) ++halvings;
    ASSERT_EQ(kept, 10.0f / float(1 << halvings));
    EXPECT_EQ(gate.accepted_safe(), 8u);
    EXPECT_EQ(state_of(*g.env), training);
    EXPECT_EQ(g.obs, obs);
    EXPECT_EQ(g.agent->gate_counters().tests, uint64_t(1 + halvings));
    EXPECT_EQ(g.agent->gate_counters().rejections, uint64_t(halvings));
    g.agent->save_actor(now);
    EXPECT_TRUE(now.m == trained.m && now.v == trained.v && now.adam_steps == trained.adam_steps);
    EXPECT_TRUE(same_temperature(now, trained));
    for (int k = halvings - 1; k <= halvings; ++k) {
        GateSetup plain;
        Stage2Gate once = begun_gate(plain, 0.0f);
        set_constant_actor(*plain.agent, 10.0f / float(1 << k));
        once.check(plain.obs.data());
        EXPECT_EQ(plain.agent->gate_counters().rejections, k == halvings ? 0u : 1u) << k;
    }
    // The shortened actor is the accepted one: the next failing actor's steps are halved
    // from it, not from the first accepted actor (mean 0).
    set_constant_actor(*g.agent, -40.0f);
    gate.check(g.obs.data());
    const float next = constant_actor_mean(*g.agent);
    bool from_kept = false;
    for (int k = 1; k <= 8; ++k) {
        const float t = 1.0f / float(1 << k);
        from_kept = from_kept || next == kept + t * (-40.0f - kept);
    }
    EXPECT_TRUE(from_kept || next == kept) << next;
}

// When no halving passes the actor is put back as without them, each halving counted.
TEST(Stage2Gate, BacktracksThatAllFailPutTheActorBack) {
    GateSetup g("stage2_gate=8;stage2_gate_backtracks=2");
    Stage2Gate gate = begun_gate(g, 0.0f);
    ActorSnapshot accepted, now;
    g.agent->save_actor(accepted);
    set_constant_actor(*g.agent, 40.0f);  // 20 and 10 saturate the push as well
    gate.check(g.obs.data());
    g.agent->save_actor(now);
    EXPECT_TRUE(same_snapshot(now, accepted));
    EXPECT_EQ(g.agent->gate_counters().tests, 3u);
    EXPECT_EQ(g.agent->gate_counters().rejections, 3u);
}

// An agent entering stage 2 with the constant actor `stage1_mean` (the actor the floor puts
// back), then given the actor `mean`, under the gate options `options`.
struct FloorSetup {
    std::unique_ptr<Agent> agent;
    std::unique_ptr<sim::Episode> env = sim::make_builtin("cartpole", kShortEpisodes, 5);
    std::vector<float> obs = std::vector<float>(4);

    FloorSetup(const std::string &options, float stage1_mean, float mean)
        : agent(make_agent(std::string(kTiny) + ";" + options)) {
        set_constant_actor(*agent, stage1_mean);
        agent->set_stage(2);
        set_constant_actor(*agent, mean);
        env->reset(obs.data());
    }
    float actor_mean() const { return constant_actor_mean(*agent); }
};

// stage2_gate_floor=stage1: a call given an actor less safe than stage 1's begins on stage 1's,
// with the optimizer left as it was. Without the floor (the default) the call accepts the
// actor it is given, which is the leak across calls that the floor closes.
TEST(Stage2Gate, TheFloorBeginsOnTheStageOneActorWhenItKeepsMoreSafe) {
    for (int floor = 0; floor < 2; ++floor) {
        FloorSetup g(std::string("stage2_gate=8;stage2_gate_floor=") + (floor ? "stage1" : "none"),
                     0.0f, 10.0f);
        train_stage2_briefly(*g.agent);  // moments the floor must keep
        set_constant_actor(*g.agent, 10.0f);
        ActorSnapshot before, after;
        g.agent->save_actor(before);
        ASSERT_GT(before.adam_steps, 0u);
        const std::vector<double> training = state_of(*g.env);
        Stage2Gate gate(*g.agent, *g.env, 2, 8);
        gate.begin(g.obs.data());
        EXPECT_EQ(state_of(*g.env), training);
        EXPECT_EQ(gate.accepted_safe(), floor ? 8u : 0u);
        EXPECT_EQ(g.actor_mean(), floor ? 0.0f : 10.0f);
        EXPECT_EQ(g.agent->gate_counters().tests, floor ? 1u : 0u);
        EXPECT_EQ(g.agent->gate_counters().rejections, floor ? 1u : 0u);
        g.agent->save_actor(after);
        EXPECT_TRUE(after.m == before.m && after.v == before.v &&
                    after.adam_steps == before.adam_steps);
        EXPECT_TRUE(same_temperature(after, before));
        // From there the gate ratchets from stage 1's count: the unsafe actor is put back.
        set_constant_actor(*g.agent, 10.0f);
        gate.check(g.obs.data());
        EXPECT_EQ(g.actor_mean(), floor ? 0.0f : 10.0f);
    }
}

// The floor puts stage 1 back only with strictly more safe episodes: an actor as safe stays,
// and one that keeps every episode safe, or that is the stage-1 actor, is not compared.
TEST(Stage2Gate, TheFloorKeepsAnActorAsSafeAsStageOne) {
    FloorSetup safe("stage2_gate=8;stage2_gate_floor=stage1", 0.0f, 0.01f);
    Stage2Gate gate(*safe.agent, *safe.env, 2, 8);
    gate.begin(safe.obs.data());
    EXPECT_EQ(gate.accepted_safe(), 8u);
    EXPECT_EQ(safe.actor_mean(), 0.01f);
    EXPECT_EQ(safe.agent->gate_counters().tests, 0u);

    FloorSetup same("stage2_gate=8;stage2_gate_floor=stage1", 10.0f, 10.0f);
    Stage2Gate first(*same.agent, *same.env, 2, 8);
    first.begin(same.obs.data());
    EXPECT_EQ(first.accepted_safe(), 0u);
    EXPECT_EQ(same.agent->gate_counters().tests, 0u);

    FloorSetup unsafe("stage2_gate=8;stage2_gate_floor=stage1", -10.0f, 10.0f);
    Stage2Gate second(*unsafe.agent, *unsafe.env, 2, 8);
    second.begin(unsafe.obs.data());
    EXPECT_EQ(second.accepted_safe(), 0u);
    EXPECT_EQ(unsafe.actor_mean(), 10.0f);
    EXPECT_EQ(unsafe.agent->gate_counters().tests, 1u);
    EXPECT_EQ(unsafe.agent->gate_counters().rejections, 0u);
}

// stage2_gate_redraw=N: after every N tests the starts are drawn again and the accepted actor
// measured on them, with the floor's comparison each time (counted as a test).
TEST(Stage2Gate, RedrawMeasuresAgainAfterEveryNTests) {
    for (int redraw = 0; redraw <= 2; ++redraw) {
        FloorSetup g(
            "stage2_gate=8;stage2_gate_floor=stage1;stage2_gate_redraw=" + std::to_string(redraw),
            -10.0f, 10.0f);
        Stage2Gate gate(*g.agent, *g.env, 2, 8);
        gate.begin(g.obs.data());
        for (int k = 0; k < 2; ++k) gate.check(g.obs.data());
        // begin's comparison, two tests, and a comparison at each redraw.
        const uint64_t redraws = redraw == 0 ? 0 : 2 / redraw;
        EXPECT_EQ(g.agent->gate_counters().tests, 3u + redraws) << "redraw " << redraw;
        EXPECT_EQ(g.agent->gate_counters().rejections, 0u);
    }
}

// A redraw draws new starts even when no training episode began since the last draw (the
// training stream moves only at a reset): some constant actor, safe from some starts of a
// wider reset and not from others, is measured at another count after a redraw.
TEST(Stage2Gate, RedrawDrawsOtherStartsWithoutATrainingReset) {
    bool moved = false;
    for (float mean = 0.1f; mean < 1.0f && !moved; mean += 0.1f) {
        FloorSetup g("stage2_gate=8;stage2_gate_redraw=1", 0.0f, mean);
        g.env = sim::make_builtin("cartpole", "max_steps=20;reset_scale=0.3", 5);
        g.env->reset(g.obs.data());
        Stage2Gate gate(*g.agent, *g.env, 2, 8);
        gate.begin(g.obs.data());
        const uint32_t first = gate.accepted_safe();
        for (int k = 0; k < 6; ++k) {
            gate.check(g.obs.data());
            moved = moved || gate.accepted_safe() != first;
        }
    }
    EXPECT_TRUE(moved);
}

// Within cac_train: the floor compares at the call's start and at every redraw but the one
// the call's last test would trigger. With a frozen actor (lr_actor_stage2=0) that, like
// stage 1's, keeps no episode safe, every comparison runs and none puts stage 1 back.
TEST(Stage2Gate, TrainingComparesAtEveryRedrawButAfterTheLastTest) {
    auto a = make_agent(std::string(kTiny) +
                        ";stage2_gate=8;stage2_gate_every=100;stage2_gate_floor=stage1;"
                        "stage2_gate_redraw=1;lr_actor_stage2=0");
    set_constant_actor(*a, 10.0f);
    a->set_stage(2);
    set_constant_actor(*a, -10.0f);
    auto env = sim::make_builtin("cartpole", kShortEpisodes, 7);
    train(*a, *env, 2, 300, nullptr, nullptr);
    // One comparison at the start, three tests, comparisons after the first two.
    EXPECT_EQ(a->gate_counters().tests, 1u + 3u + 2u);
    EXPECT_EQ(a->gate_counters().rejections, 0u);
    EXPECT_EQ(constant_actor_mean(*a), -10.0f);
}

TEST(Stage2Gate, IsOffInStageOneAndWithoutEpisodes) {
    GateSetup g;
    EXPECT_FALSE(Stage2Gate(*g.agent, *g.env, 1, 8).active());
    EXPECT_FALSE(Stage2Gate(*g.agent, *g.env, 2, 0).active());
}

// Test episodes passed by the constant actor `mean` on `env_name`'s episodes under `failure`.
uint32_t passed_by_constant_actor(const char *env_name, const char *env_options, float mean,
                                  const char *failure) {
    auto env = sim::make_builtin(env_name, env_options, 3);
    const int obs_dim = int(env->obs_dim()), act_dim = int(env->act_dim());
    const std::string options = std::string(kTiny) + ";stage2_gate_failure=" + failure;
    Agent agent(obs_dim, act_dim, parse_agent_config(options.c_str(), obs_dim, act_dim), 3);
    set_constant_actor(agent, mean);
    std::vector<float> obs(static_cast<size_t>(obs_dim));
    env->reset(obs.data());
    Stage2Gate gate(agent, *env, 2, 16);
    gate.begin(obs.data());
    return gate.accepted_safe();
}

// With stage2_gate_failure=collision a test episode fails only by ending as collision_rate
// counts. On auv_pool, whose barrier keeps 1 m off obstacles, an actor passes at least as
// many test episodes as under the default rule, and some actor more; on cart-pole leaving the
// track ends the episode, so the two rules count the same.
TEST(Stage2Gate, CollisionFailureCountsOnlyContact) {
    uint32_t more = 0;
    for (float mean : {-10.0f, -0.3f, 0.0f, 0.3f, 10.0f}) {
        const uint32_t unsafe = passed_by_constant_actor("auv_pool", "", mean, "unsafe");
        const uint32_t collision = passed_by_constant_actor("auv_pool", "", mean, "collision");
        EXPECT_GE(collision, unsafe) << "mean " << mean;
        more += collision - std::min(collision, unsafe);
    }
    EXPECT_GT(more, 0u);
    for (const char *failure : {"unsafe", "collision"}) {
        EXPECT_EQ(passed_by_constant_actor("cartpole", kShortEpisodes, 10.0f, failure), 0u);
        EXPECT_EQ(passed_by_constant_actor("cartpole", kShortEpisodes, 0.0f, failure), 16u);
    }
}

// Within cac_train: after every rejected test the actor is the one after the previous test.
TEST(Stage2Gate, TrainingPutsBackToTheActorOfThePreviousTest) {
    // Several environment seeds, so that rejections and accepted moves both happen somewhere
    // even when another rounding (another -march) sends one seed's training down another path.
    size_t rejected = 0, moved = 0;
    for (uint64_t env_seed = 7; env_seed < 12; ++env_seed) {
        auto a = make_agent(std::string(kTiny) +
                            ";stage2_gate=8;stage2_gate_every=100;progress_every=100;"
                            "lr_actor_stage2=0.05;restrict=none");
        auto env = sim::make_builtin("cartpole", kShortEpisodes, env_seed);
        train(*a, *env, 1, 400, nullptr, nullptr);
        struct Seen {
            Agent *agent;
            std::vector<Floats> actors;
            std::vector<uint64_t> rejections;
        } seen{a.get(), {}, {}};
        auto on_progress = [](void *user, const cac_train_stats *s) {
            Seen &p = *static_cast<Seen *>(user);
            p.actors.push_back(p.agent->actor_params());
            p.rejections.push_back(s->gate_rejections);
            return 0;
        };
        train(*a, *env, 2, 3000, on_progress, &seen);
        ASSERT_EQ(seen.actors.size(), 30u);
        EXPECT_EQ(a->gate_counters().tests, 30u);
        size_t seed_rejected = 0;
        for (size_t i = 1; i < seen.actors.size(); ++i) {
            if (seen.rejections[i] > seen.rejections[i - 1]) {
                ++seed_rejected;
                EXPECT_EQ(seen.actors[i], seen.actors[i - 1])
                    << "seed " << env_seed << ", test " << i;
            } else {
                moved += seen.actors[i] != seen.actors[i - 1];
            }
        }
        EXPECT_EQ(seed_rejected + (seen.rejections[0] > 0), a->gate_counters().rejections)
            << "seed " << env_seed;
        rejected += seed_rejected;
    }
    // The rate is high enough that both happen: the test is not vacuous.
    EXPECT_GT(rejected, 0u);
    EXPECT_GT(moved, 0u);
}

// On one-step episodes no actor can fail a test, so the gate accepts every actor while the
// actor learns, and training is the same bits as without it: the tests draw nothing from the
// agent's or the training environment's random numbers.
TEST(Stage2Gate, TrainsTheSameBitsWhenItRejectsNothing) {
    std::vector<uint8_t> files[2];
    Floats before_stage2;
    for (int gated = 0; gated < 2; ++gated) {
        auto a = make_agent(std::string(kTiny) + ";stage2_gate_every=150;" +
                            (gated ? "stage2_gate=6" : "stage2_gate=0"));
        auto env = sim::make_builtin("cartpole", "max_steps=1", 9);
        train(*a, *env, 1, 300, nullptr, nullptr);
        before_stage2 = a->actor_params();
        train(*a, *env, 2, 700, nullptr, nullptr);
        EXPECT_NE(a->actor_params(), before_stage2);  // the accepted actors moved
        EXPECT_EQ(a->gate_counters().tests, gated ? 5u : 0u);
        EXPECT_EQ(a->gate_counters().rejections, 0u);
        a->gate_counters() = GateCounters{};
        a->set_options("stage2_gate=0");  // the options text is in the file
        a->save(files[gated]);
    }
    EXPECT_TRUE(files[0] == files[1]);
}

// A call stopped by its progress callback between tests still ends on a tested actor, and a
// call of no steps tests nothing.
TEST(Stage2Gate, AStoppedCallEndsOnATestedActor) {
    auto a =
        make_agent(std::string(kTiny) + ";stage2_gate=4;stage2_gate_every=1000;progress_every=250");
    auto env = sim::make_builtin("cartpole", kShortEpisodes, 7);
    train(*a, *env, 1, 300, nullptr, nullptr);
    train(*a, *env, 2, 0, nullptr, nullptr);
    EXPECT_EQ(a->gate_counters().tests, 0u);
    int calls = 0;
    auto stop_at_third = [](void *user, const cac_train_stats *) {
        return ++*static_cast<int *>(user) == 3 ? 1 : 0;
    };
    train(*a, *env, 2, 5000, stop_at_third, &calls);
    EXPECT_EQ(calls, 3);
    EXPECT_EQ(a->counters().env_steps, 300u + 750u);
    EXPECT_EQ(a->gate_counters().tests, 1u);
}

}  // namespace
}  // namespace cac
