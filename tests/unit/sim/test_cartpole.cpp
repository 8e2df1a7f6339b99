// The cart-pole against Gymnasium's equations. The reference numbers come from an
// independent Python reimplementation of gymnasium's CartPoleEnv.step (euler integrator,
// force = force_mag * clip(a, -1, 1), the action rounded to float32 first as the C API
// passes floats), printed with 17 significant digits.
#include <gtest/gtest.h>

#include <clocale>
#include <cmath>
#include <memory>
#include <string>

#include "core/common/error.h"
#include "core/common/options.h"
#include "sim/cartpole.h"

namespace cac {
namespace sim {
namespace {

constexpr double kThetaThreshold = 0.20943951023931953;  // 12 * 2 * pi / 360

std::unique_ptr<CartPole> make(const char *text) {
    Options options(text);
    std::unique_ptr<Env> env = make_cartpole(options);
    options.finish();
    auto *cp = dynamic_cast<CartPole *>(env.get());
    EXPECT_NE(cp, nullptr);
    env.release();
    return std::unique_ptr<CartPole>(cp);
}

struct Ref {
    double s[4];
    float a;
    double next[4];
};

// Steps from s with action a and compares the double state tightly and the float outputs
// with the tolerance a float cast allows.
void expect_step(CartPole &env, const double s[4], float a, const double next[4]) {
    env.set_state(s);
    float obs[4], h[2], l;
    env.step(&a, obs, h, &l);
    for (int i = 0; i < 4; ++i) {
        EXPECT_NEAR(env.state()[i], next[i], 1e-12) << "component " << i;
        EXPECT_NEAR(obs[i], next[i], 1e-6) << "component " << i;
    }
}

TEST(CartpoleStep, MatchesGymnasiumReference) {
    const Ref refs[] = {
        {{0, 0, 0, 0}, 0.5f, {0, 0.097560975609756101, 0, -0.14634146341463414}},
        {{0.1, -0.2, 0.05, 0.3},
         -1.0f,
         {0.096000000000000002, -0.3957976546439626, 0.056000000000000001, 0.60802331360615147}},
        // a = 2 is clipped to 1.
        {{-1.5, 0.8, -0.15, -1.2},
         2.0f,
         {-1.484, 0.99670967529866472, -0.17399999999999999, -1.5356860674755026}},
        {{1, 0.5, 0.2, 2},
         0.3f,
         {1.01, 0.55635670931059822, 0.24000000000000002, 1.9755587924051006}},
        // a = -3 is clipped to -1.
        {{1, 0.5, 0.2, 2},
         -3.0f,
         {1.01, 0.30342862983271246, 0.24000000000000002, 2.3473883283458741}},
    };
    auto env = make(nullptr);
    for (const Ref &r : refs) expect_step(*env, r.s, r.a, r.next);
}

TEST(CartpoleStep, TenStepSequence) {
    const float actions[10] = {1, -1, 0.5f, -0.25f, 0, 0.75f, -0.6f, 2.0f, -1.5f, 0.1f};
    const double expected[10][4] = {
        {0.20200000000000001, 0.2958019203787452, -0.049000000000000002, -0.25802970421173882},
        {0.20791603840757492, 0.10141251859988595, -0.054160594084234778, 0.018804185883180446},
        {0.20994428877957264, 0.1997276182072511, -0.05378451036657117, -0.14436765149902836},
        {0.21393884114371767, 0.15172604970672565, -0.056671863396551739, -0.088274440312733238},
        {0.21697336213785218, 0.15253644720901419, -0.058437352202806402, -0.10614069565549569},
        {0.22002409108203247, 0.29967671469774187, -0.060560166115916317, -0.34364515430284115},
        {0.2260176253759873, 0.18349410596542803, -0.067433069201973145, -0.18748452888838948},
        {0.22968750749529585, 0.37951278510606185, -0.071182759779740937, -0.50065459675829338},
        {0.23727776319741709, 0.18546268502765739, -0.0811958517149068, -0.23122663449786751},
        {0.24098701689797022, 0.20612006262986962, -0.085820384404864156, -0.28595597414823826},
    };
    auto env = make(nullptr);
    const double s0[4] = {0.2, 0.1, -0.05, 0.05};
    env->set_state(s0);
    for (int k = 0; k < 10; ++k) {
        float obs[4], h[2], l;
        const StepOutcome out = env->step(&actions[k], obs, h, &l);
        EXPECT_FALSE(out.terminated);
        EXPECT_FALSE(out.collided);
        for (int i = 0; i < 4; ++i) {
            EXPECT_NEAR(env->state()[i], expected[k][i], 1e-12) << "step " << k << " comp " << i;
            EXPECT_NEAR(obs[i], expected[k][i], 1e-6) << "step " << k << " comp " << i;
        }
    }
}

TEST(CartpoleStep, ActionIsClipped) {
    auto a = make(nullptr), b = make(nullptr);
    const double s[4] = {0.3, -0.1, 0.02, 0.4};
    float obs_a[4], obs_b[4], h[2], l;
    const float big = 7.5f, one = 1.0f, neg = -40.0f, minus_one = -1.0f;
    a->set_state(s);
    b->set_state(s);
    a->step(&big, obs_a, h, &l);
    b->step(&one, obs_b, h, &l);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a->state()[i], b->state()[i]);
    a->set_state(s);
    b->set_state(s);
    a->step(&neg, obs_a, h, &l);
    b->step(&minus_one, obs_b, h, &l);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a->state()[i], b->state()[i]);
}

TEST(CartpoleOptions, Defaults) {
    auto env = make("");
    EXPECT_EQ(env->obs_dim(), 4u);
    EXPECT_EQ(env->act_dim(), 1u);
    EXPECT_EQ(env->n_barriers(), 2u);
    EXPECT_EQ(env->max_episode_steps(), 500u);
    EXPECT_EQ(env->theta_threshold(), kThetaThreshold);
    const CartPoleParams &p = env->params();
    EXPECT_EQ(p.force_mag, 10.0);
    EXPECT_EQ(p.gravity, 9.8);
    EXPECT_EQ(p.masscart, 1.0);
    EXPECT_EQ(p.masspole, 0.1);
    EXPECT_EQ(p.length, 0.5);
    EXPECT_EQ(p.tau, 0.02);
    EXPECT_EQ(p.x_threshold, 2.4);
    EXPECT_EQ(p.theta_threshold_deg, 12.0);
    EXPECT_EQ(p.reset_scale, 0.8);
    EXPECT_EQ(p.reset_velocity, 0.05);
    EXPECT_EQ(p.target_x, 2.0);
    EXPECT_EQ(p.target_tolerance, 0.2);
}

TEST(CartpoleOptions, CustomForceMagChangesTheStep) {
    auto env = make("force_mag=3");
    const double s[4] = {0.1, -0.2, 0.05, 0.3};
    const double next[4] = {0.096000000000000002, -0.15974323908002488, 0.056000000000000001,
                            0.25438420008835483};
    expect_step(*env, s, 0.7f, next);
    // The default force gives a different velocity.
    auto def = make(nullptr);
    def->set_state(s);
    float obs[4], h[2], l;
    const float a = 0.7f;
    def->step(&a, obs, h, &l);
    EXPECT_GT(std::abs(def->state()[1] - next[1]), 0.05);
}

TEST(CartpoleOptions, CustomPhysics) {
    auto env = make(
        "force_mag=20;gravity=3.7;masscart=2;masspole=0.5;length=1.5;tau=0.01;"
        "max_steps=200");
    EXPECT_EQ(env->max_episode_steps(), 200u);
    const double s[4] = {0.1, -0.2, 0.05, 0.3};
    const double next[4] = {0.098000000000000004, -0.23794038592944081, 0.053000000000000005,
                            0.3198710997947648};
    expect_step(*env, s, -0.4f, next);
}

TEST(CartpoleOptions, BadValuesNameTheKey) {
    const char *cases[][2] = {
        {"force_mag=-1", "force_mag"},
        {"force_mag=0", "force_mag"},
        {"masscart=0", "masscart"},
        {"masspole=-0.1", "masspole"},
        {"length=0", "length"},
        {"tau=abc", "tau"},
        {"tau=0", "tau"},
        {"gravity=-9.8", "gravity"},
        {"x_threshold=0", "x_threshold"},
        {"theta_threshold_deg=0", "theta_threshold_deg"},
        {"theta_threshold_deg=120", "theta_threshold_deg"},
        {"reset_scale=0", "reset_scale"},
        {"reset_scale=1.5", "reset_scale"},
        {"reset_velocity=-1", "reset_velocity"},
        {"target_x=3", "target_x"},
        {"target_tolerance=0", "target_tolerance"},
        {"max_steps=0", "max_steps"},
        {"max_steps=1.5", "max_steps"},
    };
    for (const auto &c : cases) {
        SCOPED_TRACE(c[0]);
        try {
            Options options(c[0]);
            make_cartpole(options);
            ADD_FAILURE() << "no error";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
            EXPECT_NE(std::string(e.what()).find(c[1]), std::string::npos) << e.what();
        }
    }
    // Boundary values that are fine.
    EXPECT_NO_THROW(make("reset_scale=1;reset_velocity=0;gravity=0;target_x=-2.4"));
}

TEST(CartpoleOptions, LeavesFinishToTheCaller) {
    // Unknown keys may belong to the caller; make_cartpole must not reject them itself.
    Options options("force_mag=5;not_a_cartpole_key=1");
    EXPECT_NO_THROW(make_cartpole(options));
    try {
        options.finish();
        ADD_FAILURE() << "finish accepted an unknown key";
    } catch (const Error &e) {
        EXPECT_NE(std::string(e.what()).find("not_a_cartpole_key"), std::string::npos);
    }
}

TEST(CartpoleReset, RangesOverSeeds) {
    auto env = make(nullptr);
    const double xr = 0.8 * 2.4, tr = 0.8 * kThetaThreshold;
    double max_x = 0, max_t = 0, max_v = 0, max_w = 0;
    for (uint64_t seed = 0; seed < 5000; ++seed) {
        float obs[4], h[2], l;
        env->reset(seed, obs, h, &l);
        const double *s = env->state();
        ASSERT_LE(std::abs(s[0]), xr);
        ASSERT_LE(std::abs(s[1]), 0.05);
        ASSERT_LE(std::abs(s[2]), tr);
        ASSERT_LE(std::abs(s[3]), 0.05);
        for (int i = 0; i < 4; ++i) ASSERT_EQ(obs[i], float(s[i]));
        // The reset reports the barriers and Lyapunov value of the drawn state.
        EXPECT_FLOAT_EQ(h[0], float((2.4 * 2.4 - s[0] * s[0]) / (2.4 * 2.4)));
        EXPECT_FLOAT_EQ(h[1], float((tr * tr / 0.64 - s[2] * s[2]) / (tr * tr / 0.64)));
        EXPECT_FLOAT_EQ(l, float((s[0] - 2) * (s[0] - 2)));
        EXPECT_GT(h[0], 0.0f);
        EXPECT_GT(h[1], 0.0f);
        max_x = std::max(max_x, std::abs(s[0]));
        max_v = std::max(max_v, std::abs(s[1]));
        max_t = std::max(max_t, std::abs(s[2]));
        max_w = std::max(max_w, std::abs(s[3]));
    }
    // The draws cover the ranges, not just a corner of them.
    EXPECT_GT(max_x, 0.99 * xr);
    EXPECT_GT(max_v, 0.99 * 0.05);
    EXPECT_GT(max_t, 0.99 * tr);
    EXPECT_GT(max_w, 0.99 * 0.05);
}

TEST(CartpoleReset, DeterministicBySeed) {
    auto a = make(nullptr), b = make(nullptr);
    float oa[4], ob[4], h[2], l;
    a->reset(42, oa, h, &l);
    // Whatever happened before (another reset, steps) does not matter.
    b->reset(7, ob, h, &l);
    const float act = 0.3f;
    b->step(&act, ob, h, &l);
    b->reset(42, ob, h, &l);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(oa[i], ob[i]);
    b->reset(43, ob, h, &l);
    int same = 0;
    for (int i = 0; i < 4; ++i) same += oa[i] == ob[i];
    EXPECT_EQ(same, 0);
}

TEST(CartpoleReset, OptionsChangeTheBounds) {
    auto env = make("reset_scale=1;reset_velocity=0;x_threshold=3;theta_threshold_deg=20");
    double max_x = 0;
    for (uint64_t seed = 0; seed < 2000; ++seed) {
        float obs[4], h[2], l;
        env->reset(seed, obs, h, &l);
        const double *s = env->state();
        ASSERT_LE(std::abs(s[0]), 3.0);
        ASSERT_LE(std::abs(s[2]), 20 * 2 * 3.14159265358979323846 / 360);
        ASSERT_EQ(s[1], 0.0);
        ASSERT_EQ(s[3], 0.0);
        max_x = std::max(max_x, std::abs(s[0]));
    }
    EXPECT_GT(max_x, 2.9);  // beyond the default 80% of 2.4 and of 3
}

TEST(CartpoleTermination, AtTheBounds) {
    auto env = make(nullptr);
    float obs[4], h[2], l;
    const float a = 0;
    struct Case {
        double s[4];
        bool terminated;
    };
    const Case cases[] = {
        {{2.39, 1.0, 0, 0}, true},           // x -> 2.41
        {{-2.39, -1.0, 0, 0}, true},         // x -> -2.41
        {{2.4, 0.0, 0, 0}, false},           // exactly on the bound is still allowed
        {{2.3, 1.0, 0, 0}, false},           // x -> 2.32
        {{0, 0, 0.2, 0.5}, true},            // theta -> 0.21 > 0.2094
        {{0, 0, -0.2, -0.5}, true},          // theta -> -0.21
        {{0, 0, 0.2, 0.4}, false},           // theta -> 0.208
        {{0, 0, kThetaThreshold, 0}, false}  // on the bound (omega stays ~0 for one step)
    };
    for (const Case &c : cases) {
        env->set_state(c.s);
        const StepOutcome out = env->step(&a, obs, h, &l);
        EXPECT_EQ(out.terminated, c.terminated) << c.s[0] << " " << c.s[2];
        EXPECT_FALSE(out.collided);
        // Leaving the safe set and a negative barrier go together.
        EXPECT_EQ(out.terminated, h[0] < 0 || h[1] < 0) << c.s[0] << " " << c.s[2];
    }
}

TEST(CartpoleBarriers, HandCases) {
    auto env = make(nullptr);
    float obs[4], h[2], l;
    // x = 1.2: h1 = (5.76 - 1.44)/5.76 = 0.75; theta = thr/2: h2 = 0.75; l = 0.64.
    const double s1[4] = {1.2, 0.3, kThetaThreshold / 2, -0.1};
    env->set_state(s1);
    env->observe(obs, h, &l);
    EXPECT_NEAR(h[0], 0.75, 1e-7);
    EXPECT_NEAR(h[1], 0.75, 1e-7);
    EXPECT_NEAR(l, 0.64, 1e-7);
    // Centre: h = (1, 1), l = 4.
    const double s2[4] = {0, 0, 0, 0};
    env->set_state(s2);
    env->observe(obs, h, &l);
    EXPECT_EQ(h[0], 1.0f);
    EXPECT_EQ(h[1], 1.0f);
    EXPECT_EQ(l, 4.0f);
    // On the left wall, pole at -thr: h = (0, 0), l = 4.4^2 = 19.36.
    const double s3[4] = {-2.4, 0, -kThetaThreshold, 0};
    env->set_state(s3);
    env->observe(obs, h, &l);
    EXPECT_NEAR(h[0], 0.0, 1e-7);
    EXPECT_NEAR(h[1], 0.0, 1e-7);
    EXPECT_NEAR(l, 19.36, 1e-5);
    // Outside: x = 3: h1 = (5.76 - 9)/5.76 = -0.5625.
    const double s4[4] = {3, 0, 0, 0};
    env->set_state(s4);
    env->observe(obs, h, &l);
    EXPECT_NEAR(h[0], -0.5625, 1e-7);
    // A custom target moves l: target_x = -1, x = 0.5: l = 2.25.
    auto t = make("target_x=-1");
    const double s5[4] = {0.5, 0, 0, 0};
    t->set_state(s5);
    t->observe(obs, h, &l);
    EXPECT_NEAR(l, 2.25, 1e-7);
}

TEST(CartpoleGoal, InsideTheTolerance) {
    auto env = make(nullptr);
    float obs[4], h[2], l;
    const float a = 0;
    const double in[4] = {1.85, 0, 0, 0}, out[4] = {1.7, 0, 0, 0}, far[4] = {2.19, 0, 0, 0};
    env->set_state(in);
    EXPECT_TRUE(env->step(&a, obs, h, &l).goal_reached);
    env->set_state(far);
    EXPECT_TRUE(env->step(&a, obs, h, &l).goal_reached);
    env->set_state(out);
    EXPECT_FALSE(env->step(&a, obs, h, &l).goal_reached);
}

TEST(CartpoleDescribe, JsonWithTheState) {
    auto env = make(nullptr);
    const double s[4] = {0.25, -1.5, 0.125, 3};
    env->set_state(s);
    // A host with a comma decimal point must still get JSON numbers (if the locale exists).
    const char *old = std::setlocale(LC_NUMERIC, nullptr);
    const std::string saved = old ? old : "C";
    std::setlocale(LC_NUMERIC, "de_DE.UTF-8");
    const std::string j = env->describe();
    std::setlocale(LC_NUMERIC, saved.c_str());

    ASSERT_FALSE(j.empty());
    EXPECT_EQ(j.front(), '{');
    EXPECT_EQ(j.back(), '}');
    int depth = 0, min_depth = 1;
    for (size_t i = 0; i < j.size(); ++i) {
        if (j[i] == '{') ++depth;
        if (j[i] == '}') --depth;
        if (i + 1 < j.size()) min_depth = std::min(min_depth, depth);
    }
    EXPECT_EQ(depth, 0);
    EXPECT_GE(min_depth, 1);
    EXPECT_NE(j.find("\"env\":\"cartpole\""), std::string::npos) << j;
    EXPECT_NE(j.find("\"state\":{\"x\":0.25,\"v\":-1.5,\"theta\":0.125,\"omega\":3}"),
              std::string::npos)
        << j;
    EXPECT_NE(j.find("\"x_threshold\":2.4"), std::string::npos) << j;
    EXPECT_NE(j.find("\"theta_threshold\":0.20943951023931953"), std::string::npos) << j;
    EXPECT_NE(j.find("\"target_x\":2"), std::string::npos) << j;
    // A blown-up state still describes as JSON.
    const double bad[4] = {INFINITY, NAN, 0, 0};
    env->set_state(bad);
    const std::string jb = env->describe();
    EXPECT_EQ(jb.find("inf"), std::string::npos) << jb;
    EXPECT_EQ(jb.find("nan"), std::string::npos) << jb;
    EXPECT_NE(jb.find("\"x\":null"), std::string::npos) << jb;
}

}  // namespace
}  // namespace sim
}  // namespace cac
