// The agent as a whole: its actor gradient against finite differences of the loss it
// descends, determinism, checkpoint round trips that resume bit-exactly, thread-count
// independence, refusal of non-finite steps and the safety-query algebra.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "agent_fixtures.h"
#include "core/common/error.h"
#include "core/common/serialize.h"
#include "core/nn/critic_input.h"
#include "core/nn/half.h"
#include "core/nn/mlp.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

// How many of the actor's parameters have a gradient of J_family (actor_objective) within
// 2e-3 (relative) of the central difference quotient; the gradient goes to `grad`.
int actor_gradient_close_count(Agent &a, int family, Floats &grad) {
    Rng rng(11);
    std::vector<float> obs(6 * kObs), eps(6 * kAct);
    for (auto &v : obs) v = float(rng.uniform(-1, 1));
    for (auto &v : eps) v = float(rng.normal());
    a.actor_objective(obs.data(), eps.data(), family, &grad);
    Floats &p = a.actor_params_for_test();
    const float h = 1e-3f;
    int close = 0;
    for (size_t i = 0; i < p.size(); ++i) {
        const float keep = p[i];
        p[i] = keep + h;
        const double lp = a.actor_objective(obs.data(), eps.data(), family, nullptr);
        p[i] = keep - h;
        const double lm = a.actor_objective(obs.data(), eps.data(), family, nullptr);
        p[i] = keep;
        const double fd = (lp - lm) / (2 * h);
        if (std::fabs(fd - grad[i]) <= 2e-3 * (1 + std::fabs(fd))) ++close;
    }
    return close;
}

TEST(AgentGradient, ActorGradientMatchesFiniteDifferences) {
    for (int family = 0; family < 2; ++family) {
        auto a = make_agent(kSmall, 7);
        fill(*a, 50, 1);
        a->set_stage(2);
        for (int i = 0; i < 5; ++i) a->gradient_step();  // move away from the initialisation
        Floats grad;
        const int close = actor_gradient_close_count(*a, family, grad);
        // ReLU kinks and the switch between the twins make a few difference quotients lie;
        // everything else must agree.
        EXPECT_GE(close, int(grad.size() * 95 / 100)) << "family " << family;
    }
}

// restrict_anchor's term in J2, against finite differences, with the actor moved well away
// from the stage-1 policy so that the term dominates; and the term is really there: the
// gradient differs from the one without it by more than the check's tolerance.
TEST(AgentGradient, AnchorGradientMatchesFiniteDifferences) {
    Floats plain;
    for (const char *anchor : {"0", "1000"}) {
        const std::string opts = std::string(kSmall) + ";restrict_anchor=" + anchor;
        auto a = make_agent(opts.c_str(), 7);
        fill(*a, 50, 1);
        a->set_stage(2);
        Rng move(5);
        for (auto &v : a->actor_params_for_test()) v += float(0.2 * move.normal());
        Floats grad;
        const int close = actor_gradient_close_count(*a, 1, grad);
        EXPECT_GE(close, int(grad.size() * 95 / 100)) << "restrict_anchor=" << anchor;
        if (std::string(anchor) == "0") {
            plain = grad;
        } else {
            double diff = 0, norm = 0;
            for (size_t i = 0; i < grad.size(); ++i) {
                diff += double(grad[i] - plain[i]) * (grad[i] - plain[i]);
                norm += double(plain[i]) * plain[i];
            }
            EXPECT_GT(diff, norm) << "the anchor's term should dominate here";
        }
    }
}

TEST(Agent, SameSeedSameBits) {
    auto a = make_agent(kSmall, 3), b = make_agent(kSmall, 3), c = make_agent(kSmall, 4);
    EXPECT_TRUE(a->same_state(*b));
    EXPECT_FALSE(a->same_state(*c));
    fill(*a, 60, 2);
    fill(*b, 60, 2);
    for (int i = 0; i < 10; ++i) a->gradient_step(), b->gradient_step();
    a->set_stage(2);
    b->set_stage(2);
    for (int i = 0; i < 10; ++i) a->gradient_step(), b->gradient_step();
    EXPECT_TRUE(a->same_state(*b));
}

TEST(Agent, ThreadCountDoesNotChangeResults) {
    const char *two = "actor_hidden=8,8;critic_hidden=8,8;batch=6;buffer=500;warmup=0;threads=2";
    auto a = make_agent(kSmall, 5);
    auto b = std::make_unique<Agent>(kObs, kAct, parse_agent_config(two, kObs, kAct), 5);
    fill(*a, 60, 9);
    fill(*b, 60, 9);
    a->set_stage(2);
    b->set_stage(2);
    for (int i = 0; i < 20; ++i) a->gradient_step(), b->gradient_step();
    // Options differ (threads), so compare what is learned, not the whole file.
    for (float o0 : {-0.5f, 0.0f, 0.7f}) {
        const float obs[kObs] = {o0, 0.2f, -0.1f};
        Safety sa, sb;
        a->query_safety(1, obs, nullptr, &sa);
        b->query_safety(1, obs, nullptr, &sb);
        EXPECT_EQ(sa.value, sb.value);
    }
    EXPECT_EQ(a->actor_params(), b->actor_params());
    EXPECT_EQ(a->safety_critic().params[1], b->safety_critic().params[1]);
    EXPECT_EQ(a->navigation_critic().target[0], b->navigation_critic().target[0]);
}

TEST(Agent, CheckpointRoundTripResumesBitExactly) {
    auto a = make_agent(kSmall, 8);
    fill(*a, 80, 4);
    for (int i = 0; i < 7; ++i) a->gradient_step();
    a->set_stage(2);
    a->gradient_step();
    auto b = round_trip(*a);
    EXPECT_TRUE(a->same_state(*b));
    EXPECT_EQ(b->stage(), 2);
    for (int i = 0; i < 5; ++i) a->gradient_step(), b->gradient_step();
    fill(*a, 5, 77);
    fill(*b, 5, 77);
    float act_a[kAct], act_b[kAct];
    const float obs[kObs] = {0.1f, 0.2f, 0.3f};
    a->act(obs, false, act_a);
    b->act(obs, false, act_b);
    EXPECT_EQ(act_a[0], act_b[0]);
    EXPECT_TRUE(a->same_state(*b));
}

TEST(Agent, CorruptCheckpointIsFormatError) {
    auto a = make_agent(kSmall, 8);
    fill(*a, 10, 4);
    std::vector<uint8_t> file;
    a->save(file);
    for (size_t pos : {size_t(0), size_t(9), size_t(20), file.size() / 2, file.size() - 1}) {
        std::vector<uint8_t> bad = file;
        bad[pos] ^= 0x40;
        const uint8_t *payload;
        size_t size;
        try {
            unwrap_file(kFileKindAgent, bad, &payload, &size);
            Agent::load(payload, size);
            ADD_FAILURE() << "flipped byte " << pos << " was accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_FORMAT) << "byte " << pos;
        }
    }
}

TEST(Agent, NonFiniteStepsAreRefused) {
    auto a = make_agent(kSmall, 2);
    // Finite but enormous observations overflow the gradients (activations ~1e30 times
    // regression errors ~1e30).
    for (int i = 0; i < 20; ++i) {
        float o[kObs] = {1e30f, -1e30f, 1e30f}, act[kAct] = {0.5f, -0.5f}, h[2] = {1, 1};
        a->observe(Transition{o, act, o, h, h, 2, 1.0f, 2.0f, false});
    }
    a->set_stage(2);
    for (int i = 0; i < 3; ++i) a->gradient_step();
    EXPECT_GT(a->counters().refused_steps, 0u);
    for (float v : a->navigation_critic().params[0]) ASSERT_TRUE(std::isfinite(v));
    for (float v : a->actor_params()) ASSERT_TRUE(std::isfinite(v));
}

TEST(Agent, ObserveRejectsNonFiniteAndStoresNothing) {
    auto a = make_agent(kSmall, 2);
    float o[kObs] = {0.1f, NAN, 0.3f}, act[kAct] = {0.5f, -0.5f}, h[2] = {1, 1};
    try {
        a->observe(Transition{o, act, o, h, h, 2, 0, 0, false});
        FAIL();
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_NONFINITE);
    }
    EXPECT_EQ(a->buffer().size(), 0u);
}

// The restricted update's promise, on the step actually taken: in stage 2 with
// restrict_space=step the actor's parameter change never points up the safety loss's gradient
// (c = 0), and with cos:DELTA it makes at least that angle with its descent direction.
TEST(AgentRestrict, StageTwoStepRespectsTheSafetyGradient) {
    for (const char *mode : {"zero", "cos:0.5"}) {
        // The first-order rule itself: the step check would scale or refuse steps.
        const std::string opts = std::string(kSmall) + ";restrict_check=none;restrict=" + mode;
        auto a = make_agent(opts.c_str(), 12);
        fill(*a, 80, 6);
        a->set_stage(2);
        for (int i = 0; i < 30; ++i) {
            const Floats before = a->actor_params();
            a->gradient_step();
            const Floats &g1 = a->last_safety_gradient();
            double dot = 0, nd = 0, ng = 0;
            for (size_t k = 0; k < g1.size(); ++k) {
                const double d = double(a->actor_params()[k]) - before[k];
                dot += d * g1[k];
                nd += d * d;
                ng += double(g1[k]) * g1[k];
            }
            const double cosine = -dot / std::sqrt(nd * ng + 1e-300);  // descent: d = -lr e
            const double need = std::string(mode) == "zero" ? 0.0 : 0.5;
            EXPECT_GE(cosine, need - 1e-3) << mode << " step " << i;
        }
        EXPECT_GT(a->counters().restrict_projected + a->counters().restrict_unconstrained, 0u);
    }
}

// The stage-2 step check, recomputed from outside: after every step the batch's safety
// loss is at most the check's reference plus its tolerance. Large steps
// (lr_actor_stage2=0.05) make the first-order rule alone break that, which the last mode
// shows, so the check is what keeps it.
TEST(AgentStepCheck, AcceptedStepsKeepTheBatchSafety) {
    for (const char *mode : {"step", "stage1", "none"}) {
        const std::string opts =
            std::string(kSmall) +
            ";lr_actor_stage2=0.05;restrict_tolerance=0;restrict_check=" + mode;
        auto a = make_agent(opts.c_str(), 21);
        fill(*a, 120, 9);
        for (int i = 0; i < 20; ++i) a->gradient_step();
        a->set_stage(2);
        const Floats stage1 = a->actor_params();
        EXPECT_EQ(a->stage1_actor(), stage1);
        const auto [violations, moved] =
            count_check_violations(*a, stage1, std::string(mode) == "stage1", nullptr, 150);
        if (std::string(mode) == "none") {
            EXPECT_GT(violations, 10) << "the test's steps are too small to tell";
            EXPECT_EQ(a->check_counters().backtracks + a->check_counters().rejected, 0u);
        } else {
            EXPECT_EQ(violations, 0) << mode;
            EXPECT_GT(a->check_counters().backtracks, 0u) << mode;
            EXPECT_GT(moved, 10) << mode << ": the check should not refuse every step";
        }
    }
}

// restrict_check=drift, recomputed from outside: after every stage-2 step the batch's safety
// loss has risen since the stage-1 policy by at most the tolerance times V_max times
// (1 - gamma), or not at all in the step. Without a check, and with the default stage1 rule,
// whose tolerance is per step, the same large steps go past that bound often; drift still
// lets steps through.
TEST(AgentStepCheck, DriftBoundsTheFallSinceStageOne) {
    const double tolerance = 0.001;
    for (const char *mode : {"drift", "stage1", "none"}) {
        const std::string opts =
            std::string(kSmall) +
            ";lr_actor_stage2=0.05;restrict_backtracks=12;restrict_tolerance=" +
            std::to_string(tolerance) + ";restrict_check=" + mode;
        auto a = make_agent(opts.c_str(), 21);
        fill(*a, 120, 9);
        for (int i = 0; i < 20; ++i) a->gradient_step();
        a->set_stage(2);
        const Floats stage1 = a->actor_params();
        const double allowed = tolerance * a->config().v_max() * (1.0 - a->config().gamma);
        int beyond = 0, moved = 0;
        for (int i = 0; i < 150; ++i) {
            const Floats before = a->actor_params();
            a->gradient_step();
            const Floats after = a->actor_params();
            const Floats &obs = a->last_batch_obs();
            const double now = batch_safety_loss_of(*a, after, obs);
            const double limit = std::max(batch_safety_loss_of(*a, stage1, obs) + allowed,
                                          batch_safety_loss_of(*a, before, obs));
            // 1e-9: the same sums in double of float values, recomputed in another order.
            if (now > limit + 1e-9) ++beyond;
            moved += after != before;
        }
        std::printf("[   info   ] %s: %d of 150 steps beyond the bound, %d moved\n", mode, beyond,
                    moved);
        if (std::string(mode) == "drift") {
            EXPECT_EQ(beyond, 0);
            EXPECT_GT(a->check_counters().backtracks, 0u);
            EXPECT_GT(moved, 10) << "the bound should not refuse every step";
        } else {
            EXPECT_GT(beyond, 10) << mode << ": the test's steps are too small to tell";
        }
    }
}

// RMS over the batch and the action's entries of pi_det(s) under `x` minus under `y`.
double batch_action_distance(const Agent &a, const Floats &x, const Floats &y, const Floats &obs) {
    const std::vector<float> ax = deterministic_actions(a, x, obs),
                             ay = deterministic_actions(a, y, obs);
    double sq = 0;
    for (size_t i = 0; i < ax.size(); ++i) sq += double(ax[i] - ay[i]) * (ax[i] - ay[i]);
    return std::sqrt(sq / double(ax.size()));
}

// restrict_trust, recomputed from outside: no stage-2 step takes the deterministic policy's
// actions on its batch beyond the radius from the stage-1 policy's, unless it leaves them
// no farther than they were (another batch may have shown the start outside), with the
// safety check on or off; and the policy stays near the radius on a batch it never stepped
// on. Without it the same large steps go far out, so the bound is the trust region's doing;
// steps are still taken.
TEST(AgentStepCheck, TrustRegionKeepsThePolicyNearStageOne) {
    const double radius = 0.05;
    for (const char *trust : {"0.05", "0"}) {
        for (const char *check : {"none", "stage1"}) {
            const std::string opts =
                std::string(kSmall) +
                ";lr_actor_stage2=0.05;restrict_backtracks=12;restrict_check=" + check +
                ";restrict_trust=" + trust;
            auto a = make_agent(opts.c_str(), 23);
            fill(*a, 120, 9);
            for (int i = 0; i < 20; ++i) a->gradient_step();
            a->set_stage(2);
            const Floats stage1 = a->actor_params();
            const Floats held_out = a->last_batch_obs();
            int outside = 0, moved = 0;
            for (int i = 0; i < 150; ++i) {
                const Floats before = a->actor_params();
                a->gradient_step();
                const Floats &after = a->actor_params();
                const Floats &obs = a->last_batch_obs();
                const double limit =
                    std::max(radius, batch_action_distance(*a, before, stage1, obs));
                // 1e-6: float actions, compared in double in another order.
                if (batch_action_distance(*a, after, stage1, obs) > limit + 1e-6) ++outside;
                moved += after != before;
            }
            const double drift = batch_action_distance(*a, a->actor_params(), stage1, held_out);
            if (std::string(trust) == "0") {
                EXPECT_GT(outside, 10) << check << ": the test's steps are too small to tell";
                EXPECT_GT(drift, 3 * radius) << check;
            } else {
                EXPECT_EQ(outside, 0) << check;
                EXPECT_LT(drift, 2 * radius) << check;
                // The navigation gradient keeps pushing outward, so once at the radius most
                // steps are refused; the first ones are taken.
                EXPECT_GT(moved, 5) << check << ": the trust region should not refuse every step";
                EXPECT_GT(a->check_counters().backtracks, 0u) << check;
            }
        }
    }
}

// The unrestricted baseline checks nothing, and the reference policy and the counters
// survive a checkpoint.
TEST(AgentStepCheck, UnrestrictedIsNotCheckedAndStateRoundTrips) {
    const std::string opts =
        std::string(kSmall) + ";lr_actor_stage2=0.05;restrict_tolerance=0;restrict=none";
    auto a = make_agent(opts.c_str(), 22);
    fill(*a, 120, 9);
    a->set_stage(2);
    for (int i = 0; i < 50; ++i) a->gradient_step();
    EXPECT_EQ(a->check_counters().backtracks + a->check_counters().rejected, 0u);
    a->set_options("restrict=zero;restrict_check=step");
    for (int i = 0; i < 50; ++i) a->gradient_step();
    EXPECT_GT(a->check_counters().backtracks, 0u);
    auto b = round_trip(*a);
    EXPECT_EQ(b->stage1_actor(), a->stage1_actor());
    EXPECT_EQ(b->check_counters().backtracks, a->check_counters().backtracks);
    EXPECT_TRUE(a->same_state(*b));
}

// lr_actor_stage2_decay: the stage-2 actor moves by steps shrinking linearly with the rate
// and not at all once the schedule has run out, in both restriction spaces.
TEST(AgentSchedule, StageTwoActorRateDecaysToZero) {
    const AgentConfig c =
        parse_agent_config("lr_actor_stage2=1e-3;lr_actor_stage2_decay=100", kObs, kAct);
    EXPECT_DOUBLE_EQ(c.stage2_actor_rate(0), 1e-3);
    EXPECT_DOUBLE_EQ(c.stage2_actor_rate(25), 7.5e-4);
    EXPECT_DOUBLE_EQ(c.stage2_actor_rate(100), 0.0);
    EXPECT_DOUBLE_EQ(c.stage2_actor_rate(1000), 0.0);
    EXPECT_DOUBLE_EQ(parse_agent_config("lr_actor_stage2=1e-3", kObs, kAct).stage2_actor_rate(1e9),
                     1e-3);
    for (const char *space : {"step", "gradient"}) {
        const std::string opts =
            std::string(kSmall) + ";lr_actor_stage2_decay=3;restrict_space=" + space;
        auto a = make_agent(opts.c_str(), 4);
        fill(*a, 80, 2);
        a->set_stage(2);
        for (int i = 0; i < 6; ++i) {
            const Floats before = a->actor_params();
            a->gradient_step();
            double moved = 0;
            for (size_t k = 0; k < before.size(); ++k)
                moved = std::max(moved, std::fabs(double(a->actor_params()[k]) - before[k]));
            if (i < 3)
                EXPECT_GT(moved, 0.0) << space << " step " << i;
            else
                EXPECT_EQ(moved, 0.0) << space << " step " << i;
        }
    }
}

// lr_actor_stage2 changed on a live agent takes effect at the next step, in both spaces.
TEST(AgentSchedule, StageTwoRateChangesOnALiveAgent) {
    for (const char *space : {"step", "gradient"}) {
        const std::string opts = std::string(kSmall) + ";lr_actor_stage2=0;restrict_space=" + space;
        auto a = make_agent(opts.c_str(), 8);
        fill(*a, 80, 3);
        a->set_stage(2);
        Floats before = a->actor_params();
        a->gradient_step();
        EXPECT_EQ(a->actor_params(), before) << space << ": moved at rate 0";
        a->set_options("lr_actor_stage2=1e-3");
        before = a->actor_params();
        a->gradient_step();
        EXPECT_NE(a->actor_params(), before) << space << ": did not move at rate 1e-3";
    }
}

// stage2_critic_warmup: its first stage-2 steps train the critics while the actor and the
// entropy temperature hold; the step after it moves both.
TEST(AgentSchedule, CriticWarmupHoldsTheActorAndTheTemperature) {
    const std::string opts = std::string(kSmall) + ";stage2_critic_warmup=3";
    auto a = make_agent(opts.c_str(), 5);
    fill(*a, 80, 4);
    for (int i = 0; i < 4; ++i) a->gradient_step();  // stage 1 moves the temperature
    a->set_stage(2);
    const Floats actor = a->actor_params();
    const double alpha = a->alpha();
    for (int i = 0; i < 3; ++i) {
        const Floats critic = a->navigation_critic().params[0];
        a->gradient_step();
        EXPECT_EQ(a->actor_params(), actor) << "warm-up step " << i;
        EXPECT_EQ(a->alpha(), alpha) << "warm-up step " << i;
        EXPECT_NE(a->navigation_critic().params[0], critic) << "warm-up step " << i;
    }
    a->gradient_step();
    EXPECT_NE(a->actor_params(), actor);
    EXPECT_NE(a->alpha(), alpha);
}

// The first twin's output at (obs, act), for networks of width <= 16.
float first_twin_output(const TwinCritic &c, const float *obs, const float *act) {
    std::vector<float> in(obs, obs + kObs);
    in.insert(in.end(), act, act + kAct);
    float q[1], s1[16], s2[16];
    mlp_forward_scratch(c.layout, c.params[0].data(), in.data(), 1, s1, s2, q);
    return q[0];
}

TEST(AgentTerminal, UnsafeTerminationGetsTheStayingValue) {
    // One transition that ends in an unsafe state: the navigation critic's regression target
    // is r2 + gamma * (-beta0 L' / (1 - gamma)) with L = l^lyapunov_power; with a fresh
    // critic that pulls its outputs on this sample far below the plain target r2.
    struct Case {
        const char *options;
        double want;
    };
    const Case cases[] = {
        // r2 = -max(4 - 0.9 * 4, 0) = -0.4; staying: -0.1 * 4 / 0.01 = -40.
        {"unsafe_terminal_value=1", -0.4 + 0.99 * -40.0},
        {"unsafe_terminal_value=0", -0.4},
        // L = sqrt(4) = 2: r2 = -max(2 - 0.9 * 2, 0) = -0.2; staying: -0.1 * 2 / 0.01 = -20.
        {"unsafe_terminal_value=1;lyapunov_power=0.5", -0.2 + 0.99 * -20.0},
        {"unsafe_terminal_value=0;lyapunov_power=0.5", -0.2},
    };
    for (const Case &tc : cases) {
        const std::string opts =
            std::string(
                "actor_hidden=8;critic_hidden=8;batch=4;buffer=10;warmup=0;lr_critic=0.01;") +
            tc.options;
        auto a = make_agent(opts.c_str(), 3);
        float o[kObs] = {0.5f, 0.1f, 0.0f}, act[kAct] = {0.2f, 0.2f};
        float h[2] = {0.5f, 0.5f}, h2[2] = {-0.1f, 0.5f};
        for (int i = 0; i < 4; ++i) a->observe(Transition{o, act, o, h, h2, 2, 4.0f, 4.0f, true});
        a->set_stage(2);
        for (int i = 0; i < 400; ++i) a->gradient_step();
        const float q = first_twin_output(a->navigation_critic(), o, act);
        EXPECT_NEAR(q, tc.want, 0.05 * std::fabs(tc.want) + 0.1) << tc.options;
    }
}

TEST(AgentTerminal, SafeTerminationBootstrapsOnlyTheSafetyCritic) {
    // A transition from s back to s with the policy's own deterministic action (the actor
    // does not learn), so a bootstrapping target reads the very sample being fitted:
    // y = r1 + gamma Q1(s, a). With r1 = 1 and gamma 0.5 its fixed point is 2, where a
    // terminal target stays r1 = 1. A termination in an unsafe state is terminal either
    // way; so is the navigation critic's and the trade-off critic's at any termination, and
    // a time limit made terminal by timelimit_terminal.
    enum End { kSafeEnd, kUnsafeEnd, kTimeLimit };
    struct Case {
        const char *options;
        End end;
        int stage, family;  // the critic read: 0 safety (or trade-off), 1 navigation
        double want;
    };
    // Unsafe end: h = 0.5 -> -0.1 gives exp(-0.1 - 0.9 * 0.5) = exp(-0.55); the second
    // barrier stays at 0.5 (r = 1): r1 = (exp(-0.55) + 1) / 2. l = 4 -> 4: r2 = -0.4.
    const double unsafe_r1 = 0.5 * (std::exp(-0.55) + 1.0);
    const Case cases[] = {
        {"safe_termination_bootstraps=1", kSafeEnd, 1, 0, 2.0},
        {"safe_termination_bootstraps=0", kSafeEnd, 1, 0, 1.0},
        {"safe_termination_bootstraps=1", kUnsafeEnd, 1, 0, unsafe_r1},
        {"safe_termination_bootstraps=0", kUnsafeEnd, 1, 0, unsafe_r1},
        {"safe_termination_bootstraps=1", kSafeEnd, 2, 1, -0.4},
        {"reward=tradeoff:0.5", kSafeEnd, 1, 0, 0.5 * 1.0 + 0.5 * -0.4},
        {"timelimit_terminal=0", kTimeLimit, 1, 0, 2.0},
        {"timelimit_terminal=1", kTimeLimit, 1, 0, 1.0},
    };
    for (const Case &tc : cases) {
        const std::string opts = std::string(
                                     "actor_hidden=8;critic_hidden=8;batch=4;buffer=10;warmup=0;"
                                     "lr_critic=0.01;lr_actor=0;gamma=0.5;tau=0.05;") +
                                 tc.options;
        auto a = make_agent(opts.c_str(), 3);
        float o[kObs] = {0.5f, 0.1f, 0.0f}, act[kAct];
        a->act(o, true, act);
        float h[2] = {0.5f, 0.5f}, h_safe[2] = {0.5f, 0.5f}, h_unsafe[2] = {-0.1f, 0.5f};
        const float *h2 = tc.end == kUnsafeEnd ? h_unsafe : h_safe;
        for (int i = 0; i < 4; ++i)
            a->observe(Transition{o, act, o, h, h2, 2, 4.0f, 4.0f, tc.end != kTimeLimit,
                                  tc.end == kTimeLimit});
        if (tc.stage == 2) a->set_stage(2);
        for (int i = 0; i < 1500; ++i) a->gradient_step();
        const float q =
            first_twin_output(tc.family ? a->navigation_critic() : a->safety_critic(), o, act);
        EXPECT_NEAR(q, tc.want, 0.03) << tc.options << ", ending " << tc.end << ", stage "
                                      << tc.stage << ", critic " << tc.family;
    }
}

// The payload of a's checkpoint with the options text's `;KEY=...` pair removed, as a file
// from before KEY existed would hold it. The payload: obs_dim, act_dim (u64 each), then the
// options as a u64 length and bytes.
// a's payload as format version 2 wrote it: without the step check's record at its end (a
// flag, the stage-1 actor in stage 2, two counters), the gate's two counters and the
// environment trained in after it, and without `key` in its options.
std::vector<uint8_t> payload_without_key(const Agent &a, const std::string &key) {
    std::vector<uint8_t> old = payload_of(a);
    const size_t check_bytes = 8 + 2 * 8 +
                               (a.stage1_actor().empty() ? 0 : 8 + 4 * a.stage1_actor().size()) +
                               sizeof(GateCounters) + 8 + a.trained_env().size();
    old.resize(old.size() - check_bytes);
    uint64_t len;
    std::memcpy(&len, old.data() + 16, sizeof len);
    std::string options(reinterpret_cast<const char *>(old.data() + 24), size_t(len));
    const size_t at = options.find(";" + key + "=");
    EXPECT_NE(at, std::string::npos) << options;
    if (at == std::string::npos) return old;
    options.erase(at, options.find(';', at + 1) - at);  // npos: to the end
    const uint64_t new_len = options.size();
    std::vector<uint8_t> rebuilt(old.begin(), old.begin() + 16);
    rebuilt.insert(rebuilt.end(), reinterpret_cast<const uint8_t *>(&new_len),
                   reinterpret_cast<const uint8_t *>(&new_len) + sizeof new_len);
    rebuilt.insert(rebuilt.end(), options.begin(), options.end());
    rebuilt.insert(rebuilt.end(), old.begin() + 24 + long(len), old.end());
    return rebuilt;
}

// A checkpoint from before safe_termination_bootstraps existed (its options text lacks the
// key) resumes with the terminal target it trained with; a new one keeps its own setting.
TEST(AgentTerminal, CheckpointsWithoutTheKeyLoadWithoutTheBootstrap) {
    auto a = make_agent(kSmall, 5);
    fill(*a, 20, 4);
    EXPECT_TRUE(round_trip(*a)->config().safe_termination_bootstraps);
    const std::vector<uint8_t> rebuilt = payload_without_key(*a, "safe_termination_bootstraps");
    auto b = Agent::load(rebuilt.data(), rebuilt.size(), 2);
    EXPECT_FALSE(b->config().safe_termination_bootstraps);
    EXPECT_NE(b->config().canonical.find("safe_termination_bootstraps=0"), std::string::npos);
    std::vector<uint8_t> old = payload_of(*a);
    // The payload ends with the replay buffer's episode endings, one byte each (0, 1 or 2),
    // then the calibration record (a flag, five u32 and five doubles), then the step
    // check's (a flag, no stage-1 actor in stage 1, two u64 counters), the gate's two
    // counters and the environment trained in (a length and its bytes).
    constexpr size_t kCalibrationBytes = 1 + 5 * 4 + 5 * 8, kStepCheckBytes = 8 + 2 * 8;
    old[old.size() - 1 - kCalibrationBytes - kStepCheckBytes - sizeof(GateCounters) - 8 -
        a->trained_env().size()] = 7;
    try {
        Agent::load(old.data(), old.size());
        ADD_FAILURE() << "an ending of 7 was accepted";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_FORMAT) << e.what();
    }
}

TEST(AgentQuery, StateQueryUsesTheDeterministicAction) {
    auto a = make_agent(kSmall, 6);
    fill(*a, 40, 3);
    for (int i = 0; i < 5; ++i) a->gradient_step();
    Rng rng(2);
    std::vector<float> obs(10 * kObs);
    for (auto &v : obs) v = float(rng.uniform(-1, 1));
    Safety batch_v[10], batch_q[10];
    std::vector<float> acts(10 * kAct);
    for (int j = 0; j < 10; ++j) a->act(&obs[j * kObs], true, &acts[j * kAct]);
    a->query_safety(10, obs.data(), nullptr, batch_v);
    a->query_safety(10, obs.data(), acts.data(), batch_q);
    for (int j = 0; j < 10; ++j) {
        Safety one;
        a->query_safety(1, &obs[j * kObs], nullptr, &one);
        EXPECT_NEAR(one.value, batch_v[j].value, 1e-5);
        EXPECT_NEAR(batch_v[j].value, batch_q[j].value, 1e-5);
        const double v_max = 1.0 / (1.0 - 0.99);
        const double cert = std::min(1.0, std::max(0.0, batch_v[j].value / v_max));
        EXPECT_NEAR(batch_v[j].certificate, cert, 1e-6);
        EXPECT_EQ(batch_v[j].certified, batch_v[j].certificate >= 0.95f);
    }
}

// A query alternates which twin it evaluates first (to keep the weights in cache): the answer
// must not depend on it. The twins differ, so a query that kept the wrong one, or the first
// one, would answer differently on alternate calls.
TEST(AgentQuery, RepeatedQueriesAnswerTheSameBits) {
    auto a = make_agent(kSmall, 8);
    fill(*a, 40, 3);
    for (int i = 0; i < 5; ++i) a->gradient_step();
    const float obs[kObs] = {0.3f, -0.2f, 0.7f}, act[kAct] = {0.4f};
    for (const float *action : {act, static_cast<const float *>(nullptr)}) {
        Safety first;
        a->query_safety(1, obs, action, &first);
        for (int i = 0; i < 3; ++i) {  // consecutive calls: both orders
            Safety again;
            a->query_safety(1, obs, action, &again);
            EXPECT_EQ(again.value, first.value) << "call " << i;
        }
    }
}

// query_precision=half: inner layers of odd widths (masked tails), three of them so that two
// read half weights.
const char *kHalfShapes = "actor_hidden=8,8;critic_hidden=24,40,21;batch=6;buffer=500;warmup=0";

std::vector<Safety> query_rows(const Agent &a, const std::vector<float> &obs, const float *acts) {
    std::vector<Safety> out(obs.size() / kObs);
    a.query_safety(out.size(), obs.data(), acts, out.data());
    return out;
}

std::vector<float> random_rows(int n, int width, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> v(size_t(n) * width);
    for (auto &x : v) x = float(rng.uniform(-1, 1));
    return v;
}

// Half weights answer close to the float ones, for a row alone as in a batch (to rounding:
// the float end layers sum in another order at batch 1, as the float queries do).
TEST(AgentQueryHalf, CloseToFloat) {
    const std::string opts = std::string(kHalfShapes) + ";query_precision=half";
    auto a = make_agent(opts.c_str(), 9);
    fill(*a, 40, 3);
    for (int i = 0; i < 20; ++i) a->gradient_step();
    const auto obs = random_rows(9, kObs, 4), acts = random_rows(9, kAct, 5);
    for (const float *action : {acts.data(), static_cast<const float *>(nullptr)}) {
        const auto half = query_rows(*a, obs, action);
        a->set_options("query_precision=float");
        const auto full = query_rows(*a, obs, action);
        a->set_options("query_precision=half");
        double worst = 0;
        for (size_t j = 0; j < half.size(); ++j) {
            worst = std::max(worst, double(std::fabs(half[j].value - full[j].value)));
            Safety one;
            a->query_safety(1, &obs[j * kObs], action ? action + j * kAct : nullptr, &one);
            EXPECT_NEAR(one.value, half[j].value, 1e-5) << "row " << j;
        }
        // Weights of a few tenths, rounded to 2^-11 relative: a few 1e-4 on values near 1.
        EXPECT_LT(worst, 2e-3);
        EXPECT_GT(worst, 0.0) << "the half path answered exactly as the float one";
    }
}

// The half copy follows every critic update: the trained agent answers as a freshly loaded
// one (which converts its loaded weights) does, bit for bit, and turning the option on for a
// trained agent converts its current weights.
TEST(AgentQueryHalf, FollowsTrainingCheckpointsAndTheOption) {
    const std::string opts = std::string(kHalfShapes) + ";query_precision=half";
    auto a = make_agent(opts.c_str(), 10);
    auto b = make_agent(kHalfShapes, 10);
    fill(*a, 40, 3);
    fill(*b, 40, 3);
    for (int i = 0; i < 15; ++i) a->gradient_step(), b->gradient_step();
    b->set_options("query_precision=half");
    auto loaded = round_trip(*a);
    const auto obs = random_rows(7, kObs, 6), acts = random_rows(7, kAct, 7);
    const auto qa = query_rows(*a, obs, acts.data()), ql = query_rows(*loaded, obs, acts.data()),
               qb = query_rows(*b, obs, acts.data());
    for (size_t j = 0; j < qa.size(); ++j) {
        EXPECT_EQ(qa[j].value, ql[j].value) << "row " << j;
        EXPECT_EQ(qa[j].value, qb[j].value) << "row " << j;
    }
    // Each twin's copy, not only the one that answers the minimum on these rows.
    for (const Agent *agent : {a.get(), b.get(), loaded.get()}) {
        const TwinCritic &c = agent->safety_critic();
        for (int k = 0; k < 2; ++k) {
            Halves want(c.params[k].size());
            floats_to_half(c.params[k].data(), want.size(), want.data());
            EXPECT_EQ(c.half[k], want) << "twin " << k;
        }
    }
}

// obs_scale multiplies observations before the networks: an agent with it answers on raw
// observations exactly as the same agent without it answers on scaled ones, and the scale
// survives a checkpoint.
TEST(AgentQuery, ObservationScaleIsAppliedBeforeTheNetworks) {
    auto scaled = make_agent("actor_hidden=8,8;critic_hidden=8,8;obs_scale=2,0.5,-3", 21);
    auto plain = make_agent("actor_hidden=8,8;critic_hidden=8,8", 21);
    const float obs[kObs] = {0.25f, -1.0f, 0.125f}, pre[kObs] = {0.5f, -0.5f, -0.375f};
    Safety a, b;
    scaled->query_safety(1, obs, nullptr, &a);
    plain->query_safety(1, pre, nullptr, &b);
    EXPECT_EQ(a.value, b.value);
    float act_a[kAct], act_b[kAct];
    scaled->act(obs, true, act_a);
    plain->act(pre, true, act_b);
    EXPECT_EQ(act_a[0], act_b[0]);
    auto loaded = round_trip(*scaled);
    Safety c;
    loaded->query_safety(1, obs, nullptr, &c);
    EXPECT_EQ(c.value, a.value);
    EXPECT_THROW(parse_agent_config("obs_scale=1,2", kObs, kAct), Error);  // wrong count
}

TEST(AgentConfigTest, VmaxFollowsTheTimeLimitConvention) {
    EXPECT_NEAR(parse_agent_config("", 3, 1).v_max(), 100.0, 1e-9);
    EXPECT_NEAR(parse_agent_config("timelimit_terminal=1;max_steps=500", 3, 1).v_max(),
                (1 - std::pow(0.99, 500)) / 0.01, 1e-9);
    EXPECT_NEAR(parse_agent_config("reward=tradeoff:0.25", 3, 1).v_max(), 25.0, 1e-9);
}

TEST(AgentConfigTest, BadOptionsNameTheKey) {
    const char *bad[][2] = {{"bogus=1", "bogus"},
                            {"gamma=abc", "gamma"},
                            {"gamma=1.5", "gamma"},
                            {"batch=0", "batch"},
                            {"restrict=cos:2", "restrict"},
                            {"restrict=sideways", "restrict"},
                            {"query_precision=bf16", "query_precision"},
                            {"reward=tradeoff:7", "reward"},
                            {"critic_hidden=64,,64", "critic_hidden"},
                            {"gamma", "gamma"},
                            {"tau=0.1;tau=0.2", "tau"}};
    for (const auto &b : bad) {
        try {
            parse_agent_config(b[0], 3, 1);
            ADD_FAILURE() << b[0] << " accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG) << b[0];
            EXPECT_NE(std::string(e.what()).find(b[1]), std::string::npos) << e.what();
        }
    }
}

// query_precision=auto is half exactly when the twins' inner float weights pass 512 KB:
// 3x256 (2 x 2 x 65536 weights, 1 MB) yes; 2x256 (512 KB), 64-wide and one layer no.
TEST(AgentConfigTest, QueryPrecisionAutoIsHalfOnlyForLargeTwins) {
    const struct {
        const char *options;
        bool half;
    } cases[] = {{"critic_hidden=256,256,256", true},
                 {"critic_hidden=256,256", false},
                 {"critic_hidden=257,256", true},
                 {"critic_hidden=64,64,64", false},
                 {"critic_hidden=4096", false},
                 {"", false},
                 {"critic_hidden=256,256,256;query_precision=float", false},
                 {"critic_hidden=64,64;query_precision=half", true}};
    for (const auto &c : cases) {
        // auto stays float in a build whose half products are scalar
        const bool half = c.half && (half_products_vectorized() ||
                                     std::strstr(c.options, "query_precision=half") != nullptr);
        const AgentConfig config = parse_agent_config(c.options, 17, 1);
        EXPECT_EQ(config.query_half(), half) << c.options;
        EXPECT_EQ(parse_agent_config(config.canonical.c_str(), 17, 1).query_half(), half)
            << config.canonical;
    }
    EXPECT_NE(parse_agent_config("", 17, 1).canonical.find("query_precision=auto"),
              std::string::npos);
}

// A checkpoint from before query_precision existed queries in float, as it did, even at
// the sizes where auto would choose half; one saved with auto keeps auto.
TEST(AgentQueryHalf, CheckpointsWithoutTheKeyQueryInFloat) {
    const char *opts = "actor_hidden=8;critic_hidden=300,300,300;batch=6;buffer=50;warmup=0";
    auto a = make_agent(opts, 6);
    EXPECT_EQ(a->config().query_half(), half_products_vectorized());
    EXPECT_EQ(round_trip(*a)->config().query_half(), half_products_vectorized());
    const std::vector<uint8_t> old = payload_without_key(*a, "query_precision");
    auto b = Agent::load(old.data(), old.size(), 2);
    EXPECT_FALSE(b->config().query_half());
    EXPECT_NE(b->config().canonical.find("query_precision=float"), std::string::npos);
}

// Through the agent: with an inner weight of each twin beyond the half range, a
// half-precision agent answers in float, finite and equal to a float agent's answers.
TEST(AgentQueryHalf, WeightsBeyondTheHalfRangeAreAnsweredInFloat) {
    const std::string opts = std::string(kHalfShapes) + ";query_precision=half";
    auto half = make_agent(opts.c_str(), 12);
    fill(*half, 60, 5);
    for (int i = 0; i < 3; ++i) half->gradient_step();
    TwinCritic &c = half->safety_critic_for_test();
    for (int k = 0; k < 2; ++k) c.params[k][c.layout.weight_offset(1) + 5] = 7.0e4f;
    half->set_options("query_precision=half");  // refreshes the half copies
    ASSERT_EQ(c.query_half(0, true), nullptr);
    ASSERT_EQ(c.query_half(1, true), nullptr);
    auto full = round_trip(*half);
    full->set_options("query_precision=float");
    Rng rng(13);
    for (int i = 0; i < 100; ++i) {
        float o[kObs], act[kAct];
        for (auto &v : o) v = float(rng.uniform(-1, 1));
        for (auto &v : act) v = float(rng.uniform(-1, 1));
        Safety h, f;
        half->query_safety(1, o, act, &h);
        full->query_safety(1, o, act, &f);
        ASSERT_TRUE(std::isfinite(h.value)) << i;
        ASSERT_EQ(h.value, f.value) << i;
    }
}

// A twin with a parameter beyond the half range (or NaN) keeps no half copy: its queries
// read float, so half storage never turns a large weight into an infinite answer.
TEST(AgentQueryHalf, ATwinOutsideTheHalfRangeIsQueriedInFloat) {
    TwinCritic c;
    for (int k = 0; k < 2; ++k) {
        c.params[k] = Floats(40, 0.5f);
        c.half[k].resize(40);
    }
    c.params[1][17] = 70000.0f;
    for (int k = 0; k < 2; ++k) c.convert_to_half(k);
    EXPECT_NE(c.query_half(0, true), nullptr);
    EXPECT_EQ(c.query_half(0, false), nullptr);
    EXPECT_EQ(c.query_half(1, true), nullptr);
    c.params[1][17] = -65504.0f;
    c.convert_to_half(1);
    EXPECT_NE(c.query_half(1, true), nullptr);
    EXPECT_EQ(half_to_float(c.half[1][17]), -65504.0f);
    c.params[1][3] = std::nanf("");
    c.convert_to_half(1);
    EXPECT_EQ(c.query_half(1, true), nullptr);
}

TEST(AgentConfigTest, CanonicalTextParsesBackToTheSameConfig) {
    const AgentConfig c =
        parse_agent_config("critic_hidden=32,16;gamma=0.95;restrict=dot:0.25", 3, 2);
    const AgentConfig d = parse_agent_config(c.canonical.c_str(), 3, 2);
    EXPECT_EQ(c.canonical, d.canonical);
    EXPECT_EQ(d.critic_hidden, (std::vector<int>{32, 16}));
    EXPECT_EQ(d.restrict.mode, RestrictMode::Dot);
    EXPECT_DOUBLE_EQ(d.restrict.delta, 0.25);
    EXPECT_DOUBLE_EQ(d.target_entropy, -2.0);
}

}  // namespace
}  // namespace cac
