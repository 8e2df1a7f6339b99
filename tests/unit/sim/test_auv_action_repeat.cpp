// auv_pool's action_repeat: one step holds its command for K periods of dt, exactly as K
// steps of the paper's environment would (without previous_scan, which counts steps), and
// stops at the period of a contact or the goal.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "auv_pool_fixtures.h"
#include "core/common/error.h"
#include "core/common/options.h"
#include "core/common/rng.h"
#include "sim/auv_pool.h"
#include "sim/auv_world.h"

namespace cac {
namespace sim {
namespace {

AuvPoolParams params_with_repeat(uint32_t repeat, uint32_t obstacles) {
    AuvPoolParams p = params_with_obstacles(obstacles);
    p.action_repeat = repeat;
    return p;
}

// Both pools: one obstacle `ahead` metres in front of a vehicle at (-4, 0) heading +x,
// moving at the reference speed, and the goal at (gx, gy).
void place(AuvPool &env, double ahead, double gx, double gy) {
    Box2 b;
    b.x = -4 + ahead;
    env.set_layout({b}, gx, gy);
    AuvState s;
    s.x = -4;
    s.speed = 0.9;
    env.set_state(s);
}

void expect_same_state(const AuvState &a, const AuvState &b, const std::string &where) {
    EXPECT_EQ(a.x, b.x) << where;
    EXPECT_EQ(a.y, b.y) << where;
    EXPECT_EQ(a.yaw, b.yaw) << where;
    EXPECT_EQ(a.speed, b.speed) << where;
    EXPECT_EQ(a.yaw_rate, b.yaw_rate) << where;
    EXPECT_EQ(a.speed_error, b.speed_error) << where;
    EXPECT_EQ(a.yaw_rate_error, b.yaw_rate_error) << where;
}

TEST(AuvActionRepeat, OneStepIsKStepsOfThePapersEnvironment) {
    const uint32_t K = 5;
    AuvPool one(params_with_repeat(1, 1)), held(params_with_repeat(K, 1));
    place(one, 20, 4, 4);  // the obstacle far out of the way, the goal far away
    place(held, 20, 4, 4);
    std::vector<float> o1(one.obs_dim()), ok(held.obs_dim());
    float h1, hk, l1, lk;
    Rng rng(7);
    for (int step = 0; step < 30; ++step) {
        const float a = float(rng.uniform(-1.0, 1.0));
        StepOutcome out1;
        for (uint32_t k = 0; k < K; ++k) out1 = one.step(&a, o1.data(), &h1, &l1);
        const StepOutcome outk = held.step(&a, ok.data(), &hk, &lk);
        const std::string where = "step " + std::to_string(step);
        expect_same_state(one.state(), held.state(), where);
        EXPECT_EQ(o1, ok) << where;
        EXPECT_EQ(h1, hk) << where;
        EXPECT_EQ(l1, lk) << where;
        EXPECT_EQ(out1.terminated, outk.terminated) << where;
    }
}

// Steps `env` under the constant command `a` until the episode ends; the number of steps,
// with the last outcome, observation and barrier.
struct Ending {
    int steps = 0;
    StepOutcome out;
    std::vector<float> obs;
    float barrier = 0, lyapunov = 0;
};

Ending run_to_end(AuvPool &env, float a) {
    Ending e;
    e.obs.resize(env.obs_dim());
    do {
        e.out = env.step(&a, e.obs.data(), &e.barrier, &e.lyapunov);
        ++e.steps;
    } while (!e.out.terminated && e.steps < 500);
    return e;
}

TEST(AuvActionRepeat, StopsAtThePeriodOfTheContact) {
    const uint32_t K = 7;
    AuvPool one(params_with_repeat(1, 1)), held(params_with_repeat(K, 1));
    place(one, 1.5, 4, 4);  // straight into the cube
    place(held, 1.5, 4, 4);
    const Ending e1 = run_to_end(one, 0), ek = run_to_end(held, 0);
    ASSERT_TRUE(e1.out.collided);
    ASSERT_NE(e1.steps % int(K), 0) << "the contact should fall inside a held step";
    EXPECT_TRUE(ek.out.collided);
    EXPECT_EQ(ek.steps, (e1.steps + int(K) - 1) / int(K));
    expect_same_state(one.state(), held.state(), "at the contact");
    EXPECT_EQ(e1.obs, ek.obs);
    EXPECT_EQ(e1.barrier, ek.barrier);
    EXPECT_LT(ek.barrier, 0.0f);
}

TEST(AuvActionRepeat, StopsAtThePeriodOfTheGoal) {
    const uint32_t K = 7;
    AuvPool one(params_with_repeat(1, 1)), held(params_with_repeat(K, 1));
    place(one, 20, -1, 0);  // the goal straight ahead, 3 m away
    place(held, 20, -1, 0);
    const Ending e1 = run_to_end(one, 0), ek = run_to_end(held, 0);
    ASSERT_TRUE(e1.out.goal_reached);
    ASSERT_NE(e1.steps % int(K), 0) << "the goal should fall inside a held step";
    EXPECT_TRUE(ek.out.goal_reached);
    EXPECT_EQ(ek.steps, (e1.steps + int(K) - 1) / int(K));
    expect_same_state(one.state(), held.state(), "at the goal");
    EXPECT_EQ(e1.lyapunov, ek.lyapunov);
}

TEST(AuvActionRepeat, OptionsKeepTheEpisodesDurationByDefault) {
    auto params = [](const char *text) {
        Options o(text);
        return auv_pool_params(o);
    };
    EXPECT_EQ(params("").action_repeat, 1u);
    EXPECT_EQ(params("").max_steps, 2000u);
    EXPECT_EQ(params("action_repeat=10").max_steps, 200u);
    EXPECT_EQ(params("action_repeat=3").max_steps, 667u);  // rounded up
    EXPECT_EQ(params("action_repeat=10;max_steps=50").max_steps, 50u);
    AuvPoolParams none = params_with_repeat(0, 0);  // a host filling the fields itself
    EXPECT_THROW(AuvPool{none}, Error);
    for (const char *bad : {"action_repeat=0", "action_repeat=-2", "action_repeat=1.5"}) {
        try {
            params(bad);
            ADD_FAILURE() << bad << " was accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG) << bad;
            EXPECT_NE(std::string(e.what()).find("action_repeat"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace sim
}  // namespace cac
