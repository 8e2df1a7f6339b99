// Environment state (Episode::get_state / set_state): the layouts, bit-identical replay from a
// restored state in the same and in a fresh environment (across truncations and the resets
// after them, since the episode RNG is part of the state), every rejection leaving the
// environment as it was, and restart_clock.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "sim/auv_pool.h"
#include "sim/cartpole.h"
#include "sim/custom_env.h"
#include "sim/episode.h"
#include "sim/registry.h"

namespace cac {
namespace sim {
namespace {

constexpr size_t kHead = Episode::kStateHeader;

// The fixed action sequence every rollout here follows, indexed by the step's position in the
// whole run so that a replay from step k sees the same actions.
float action_at(size_t k) {
    return float(0.6 * std::sin(0.37 * double(k)) + 0.2 * std::cos(1.3 * double(k)));
}

struct Trace {
    std::vector<float> obs;  // every observation: of each step and of each reset
    std::vector<StepInfo> infos;
    int truncations = 0, terminations = 0, resets = 0;
};

// m calls from the episode's current point: a step with action_at(k0 + k) while the episode
// runs, else a reset.
Trace run(Episode &ep, size_t k0, size_t m) {
    Trace t;
    std::vector<float> obs(ep.obs_dim());
    for (size_t k = 0; k < m; ++k) {
        if (!ep.running()) {
            ep.reset(obs.data());
            ++t.resets;
        } else {
            const float a = action_at(k0 + k);
            const StepInfo info = ep.step(&a, obs.data());
            t.infos.push_back(info);
            t.truncations += info.truncated;
            t.terminations += info.terminated;
        }
        t.obs.insert(t.obs.end(), obs.begin(), obs.end());
    }
    return t;
}

bool same_bits(float a, float b) {
    return std::memcmp(&a, &b, sizeof a) == 0;
}

void expect_same_info(const StepInfo &a, const StepInfo &b, size_t i) {
    EXPECT_TRUE(same_bits(a.r1, b.r1)) << "info " << i;
    EXPECT_TRUE(same_bits(a.r2, b.r2)) << "info " << i;
    EXPECT_TRUE(same_bits(a.barrier, b.barrier)) << "info " << i;
    EXPECT_TRUE(same_bits(a.lyapunov, b.lyapunov)) << "info " << i;
    EXPECT_EQ(a.terminated, b.terminated) << "info " << i;
    EXPECT_EQ(a.truncated, b.truncated) << "info " << i;
    EXPECT_EQ(a.unsafe, b.unsafe) << "info " << i;
    EXPECT_EQ(a.collided, b.collided) << "info " << i;
    EXPECT_EQ(a.goal_reached, b.goal_reached) << "info " << i;
}

void expect_same_trace(const Trace &a, const Trace &b) {
    ASSERT_EQ(a.obs.size(), b.obs.size());
    EXPECT_EQ(0, std::memcmp(a.obs.data(), b.obs.data(), a.obs.size() * sizeof(float)));
    ASSERT_EQ(a.infos.size(), b.infos.size());
    for (size_t i = 0; i < a.infos.size(); ++i) expect_same_info(a.infos[i], b.infos[i], i);
    EXPECT_EQ(a.truncations, b.truncations);
    EXPECT_EQ(a.terminations, b.terminations);
    EXPECT_EQ(a.resets, b.resets);
}

std::vector<double> state_of(const Episode &ep) {
    std::vector<double> s(ep.state_size());
    ep.get_state(s.data());
    return s;
}

bool same_doubles(const std::vector<double> &a, const std::vector<double> &b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// An episode stepped `n` steps from its first reset (resetting after every ending).
std::unique_ptr<Episode> advanced(const char *name, const char *options, uint64_t seed, size_t n) {
    auto ep = make_builtin(name, options, seed);
    std::vector<float> obs(ep->obs_dim());
    ep->reset(obs.data());
    run(*ep, 0, n);
    return ep;
}

// The observation the episode would report for its current state.
std::vector<float> last_obs_after(const char *name, const char *options, uint64_t seed, size_t n) {
    auto ep = make_builtin(name, options, seed);
    std::vector<float> obs(ep->obs_dim());
    ep->reset(obs.data());
    const Trace t = run(*ep, 0, n);
    return std::vector<float>(t.obs.end() - ep->obs_dim(), t.obs.end());
}

// Takes the state after N steps, records M more, restores into the same episode and into a
// fresh one of another seed, and checks both replays bit for bit.
void check_replay(const char *name, const char *options, size_t n, size_t m) {
    auto ep = advanced(name, options, 7, n);
    const std::vector<double> snap = state_of(*ep);
    const std::vector<float> snap_obs = last_obs_after(name, options, 7, n);
    const std::vector<float> snap_h(ep->barrier(), ep->barrier() + ep->n_barriers());
    const float snap_l = ep->lyapunov();
    const Trace ref = run(*ep, n, m);
    // The replay must cross an ending and the reset after it, where the episode RNG counts.
    ASSERT_GE(ref.truncations, 1);
    ASSERT_GE(ref.resets, 1);

    auto fresh = make_builtin(name, options, 12345);
    // Without the state the fresh episode's trajectory is another one.
    {
        auto other = make_builtin(name, options, 12345);
        std::vector<float> obs(other->obs_dim());
        other->reset(obs.data());
        const Trace t = run(*other, n, m);
        EXPECT_NE(0, std::memcmp(t.obs.data(), ref.obs.data(), t.obs.size() * sizeof(float)));
    }
    for (Episode *target : {ep.get(), fresh.get()}) {
        std::vector<float> obs(target->obs_dim(), -7.0f);
        target->set_state(snap.data(), snap.size(), obs.data());
        EXPECT_EQ(0, std::memcmp(obs.data(), snap_obs.data(), obs.size() * sizeof(float)));
        EXPECT_EQ(target->running(), snap[2] != 0);
        EXPECT_EQ(target->steps(), uint32_t(snap[3]));
        EXPECT_TRUE(same_doubles(state_of(*target), snap));
        for (size_t i = 0; i < snap_h.size(); ++i) {
            EXPECT_TRUE(same_bits(target->barrier()[i], snap_h[i]));
            EXPECT_TRUE(same_bits(target->prev_barrier()[i], snap_h[i]));
        }
        EXPECT_TRUE(same_bits(target->lyapunov(), snap_l));
        EXPECT_TRUE(same_bits(target->prev_lyapunov(), snap_l));
        expect_same_trace(run(*target, n, m), ref);
    }
}

// Expects set_state to throw `code` with `needle` in its message and to change nothing.
void expect_rejected(Episode &ep, const std::vector<double> &bad, cac_status code,
                     const char *needle) {
    const std::vector<double> before = state_of(ep);
    const float l = ep.lyapunov(), pl = ep.prev_lyapunov();
    const std::vector<float> h(ep.barrier(), ep.barrier() + ep.n_barriers());
    const bool running = ep.running();
    std::vector<float> obs(ep.obs_dim(), 0.0f);
    try {
        ep.set_state(bad.data(), bad.size(), obs.data());
        ADD_FAILURE() << "accepted a state that should fail with '" << needle << "'";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), code) << e.what();
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_TRUE(same_doubles(state_of(ep), before)) << needle;
    EXPECT_TRUE(same_bits(ep.lyapunov(), l));
    EXPECT_TRUE(same_bits(ep.prev_lyapunov(), pl));
    EXPECT_EQ(0, std::memcmp(ep.barrier(), h.data(), h.size() * sizeof(float)));
    EXPECT_EQ(ep.running(), running);
}

std::vector<double> with(std::vector<double> s, size_t i, double v) {
    s[i] = v;
    return s;
}

// The rejections every environment shares: the header and the generic checks.
void check_header_rejections(Episode &ep, const std::vector<double> &s) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> shorter(s.begin(), s.end() - 1), longer(s);
    longer.push_back(0.0);
    expect_rejected(ep, shorter, CAC_ERR_SIZE_MISMATCH, "len");
    expect_rejected(ep, longer, CAC_ERR_SIZE_MISMATCH, "len");
    expect_rejected(ep, with(s, kHead, nan), CAC_ERR_NONFINITE, "state[12] is NaN");
    expect_rejected(ep, with(s, 5, -inf), CAC_ERR_NONFINITE, "state[5] is infinite");
    expect_rejected(ep, with(s, 0, s[0] == 1 ? 2 : 1), CAC_ERR_INVALID_ARG, "kind");
    expect_rejected(ep, with(s, 1, 2), CAC_ERR_INVALID_ARG, "version");
    expect_rejected(ep, with(s, 2, 0.5), CAC_ERR_INVALID_ARG, "running");
    expect_rejected(ep, with(s, 3, -1), CAC_ERR_INVALID_ARG, "steps");
    expect_rejected(ep, with(s, 3, 2.5), CAC_ERR_INVALID_ARG, "steps");
    expect_rejected(ep, with(s, 3, 1e9), CAC_ERR_INVALID_ARG, "steps");
    expect_rejected(ep, with(s, 4, 4294967296.0), CAC_ERR_INVALID_ARG, "rng[0].low");
    expect_rejected(ep, with(s, 11, 0.5), CAC_ERR_INVALID_ARG, "rng[3].high");
    std::vector<double> zero_rng(s);
    for (size_t i = 4; i < kHead; ++i) zero_rng[i] = 0.0;
    expect_rejected(ep, zero_rng, CAC_ERR_INVALID_ARG, "rng");
}

const char *kCartpole = "max_steps=15";
const char *kAuv = "max_steps=25";

// ---------------------------------------------------------------------------------------

TEST(EnvStateLayout, CartpoleHeaderAndState) {
    auto ep = advanced("cartpole", kCartpole, 3, 4);
    const std::vector<double> s = state_of(*ep);
    ASSERT_EQ(s.size(), kHead + 4);
    EXPECT_EQ(s[0], 1.0);  // cartpole's tag
    EXPECT_EQ(s[1], 1.0);  // layout version
    EXPECT_EQ(s[2], 1.0);  // running
    EXPECT_EQ(s[3], 4.0);  // steps
    for (size_t i = 4; i < kHead; ++i) {
        EXPECT_EQ(s[i], std::floor(s[i]));
        EXPECT_GE(s[i], 0.0);
        EXPECT_LE(s[i], 4294967295.0);
    }
    const auto &cp = dynamic_cast<const CartPole &>(ep->env());
    for (int i = 0; i < 4; ++i) EXPECT_EQ(s[kHead + i], cp.state()[i]);
    // The generator moves at a reset, so the RNG words differ from the start's.
    auto fresh = make_builtin("cartpole", kCartpole, 3);
    std::vector<float> obs(4);
    fresh->reset(obs.data());
    const std::vector<double> after_reset = state_of(*fresh);
    EXPECT_EQ(after_reset[3], 0.0);
    auto more = make_builtin("cartpole", kCartpole, 3);
    more->reset(obs.data());
    more->reset(obs.data());
    EXPECT_FALSE(same_doubles(state_of(*more), after_reset));
}

TEST(EnvStateLayout, AuvPoolState) {
    auto ep = advanced("auv_pool", kAuv, 3, 6);
    const std::vector<double> s = state_of(*ep);
    const auto &auv = dynamic_cast<const AuvPool &>(ep->env());
    const size_t n = auv.params().obstacles;
    ASSERT_EQ(n, 9u);
    ASSERT_EQ(s.size(), kHead + 14 + 5 * n);
    EXPECT_EQ(s[0], 2.0);  // auv_pool's tag
    EXPECT_EQ(s[3], 6.0);
    const double *e = s.data() + kHead;
    const AuvState &v = auv.state();
    const double vehicle[7] = {v.x,        v.y,           v.yaw,           v.speed,
                               v.yaw_rate, v.speed_error, v.yaw_rate_error};
    for (int i = 0; i < 7; ++i) EXPECT_EQ(e[i], vehicle[i]) << i;
    EXPECT_EQ(e[7], 6.0);  // the env's own step count
    EXPECT_EQ(e[8], 0.0);  // not collided
    EXPECT_EQ(e[11], auv.goal_x());
    EXPECT_EQ(e[12], auv.goal_y());
    EXPECT_EQ(e[13], double(n));
    for (size_t i = 0; i < n; ++i) {
        const Box2 &b = auv.world().obstacles()[i];
        const double *o = e + 14 + 5 * i;
        EXPECT_EQ(o[0], b.x);
        EXPECT_EQ(o[1], b.y);
        EXPECT_EQ(o[2], b.length);
        EXPECT_EQ(o[3], b.width);
        EXPECT_EQ(o[4], b.yaw);
    }
    // The start is a corner 1 m from both walls of the 5 m pool.
    EXPECT_EQ(std::abs(e[9]), 4.0);
    EXPECT_EQ(std::abs(e[10]), 4.0);
}

TEST(EnvStateReplay, CartpoleBitIdenticalAcrossTruncationAndReset) {
    check_replay("cartpole", kCartpole, 9, 60);
}

TEST(EnvStateReplay, AuvPoolBitIdenticalAcrossTruncationAndReset) {
    check_replay("auv_pool", kAuv, 17, 90);
}

// The scans previous_scan keeps are part of the state: a replay from the middle of an
// episode sees the same delayed ranges.
TEST(EnvStateReplay, AuvPoolWithPreviousScanBitIdentical) {
    check_replay("auv_pool", "max_steps=25;previous_scan=7", 17, 90);
}

TEST(EnvStateReplay, StateOfAnEndedEpisodeRestoresTheNextReset) {
    for (const char *name : {"cartpole", "auv_pool"}) {
        const char *options = name[0] == 'c' ? kCartpole : kAuv;
        auto ep = make_builtin(name, options, 5);
        std::vector<float> obs(ep->obs_dim());
        ep->reset(obs.data());
        while (ep->running()) run(*ep, 0, 1);
        const std::vector<double> snap = state_of(*ep);
        EXPECT_EQ(snap[2], 0.0) << name;
        const Trace ref = run(*ep, 0, 20);  // a reset, then steps
        auto fresh = make_builtin(name, options, 99);
        fresh->set_state(snap.data(), snap.size(), obs.data());
        EXPECT_FALSE(fresh->running());
        const float a = 0;
        EXPECT_THROW(fresh->step(&a, obs.data()), Error);
        expect_same_trace(run(*fresh, 0, 20), ref);
    }
}

TEST(EnvStateReject, CartpoleChangesNothing) {
    auto ep = advanced("cartpole", kCartpole, 11, 5);
    const std::vector<double> s = state_of(*ep);
    auto twin = advanced("cartpole", kCartpole, 11, 5);
    const Trace ref = run(*twin, 5, 50);

    check_header_rejections(*ep, s);
    expect_rejected(*ep, with(s, kHead + 0, 2.5), CAC_ERR_INVALID_ARG, "state x");
    expect_rejected(*ep, with(s, kHead + 0, -2.41), CAC_ERR_INVALID_ARG, "x_threshold");
    expect_rejected(*ep, with(s, kHead + 2, 0.21), CAC_ERR_INVALID_ARG, "state theta");
    expect_rejected(*ep, with(s, kHead + 1, 1e39), CAC_ERR_INVALID_ARG, "state v");
    // A state from the other environment is another size.
    auto auv = advanced("auv_pool", kAuv, 1, 2);
    expect_rejected(*ep, state_of(*auv), CAC_ERR_SIZE_MISMATCH, "len");

    // The boundary itself is inside the world.
    {
        auto edge = make_builtin("cartpole", kCartpole, 1);
        std::vector<float> obs(4);
        edge->set_state(with(s, kHead + 0, 2.4).data(), s.size(), obs.data());
        EXPECT_EQ(obs[0], 2.4f);
    }
    // After all the rejections the episode goes on as its twin.
    expect_same_trace(run(*ep, 5, 50), ref);
}

// The state with the vehicle moved onto obstacle 0's centre (a hull in contact).
std::vector<double> in_contact(std::vector<double> s) {
    s[kHead + 0] = s[kHead + 14 + 0];
    s[kHead + 1] = s[kHead + 14 + 1];
    return s;
}

TEST(EnvStateReject, AuvPoolChangesNothing) {
    auto ep = advanced("auv_pool", kAuv, 11, 8);
    const std::vector<double> s = state_of(*ep);
    auto twin = advanced("auv_pool", kAuv, 11, 8);
    const Trace ref = run(*twin, 8, 60);
    const auto &auv = dynamic_cast<const AuvPool &>(ep->env());
    const std::vector<double> ranges(auv.ranges(), auv.ranges() + auv.params().beams);

    check_header_rejections(*ep, s);
    const size_t e = kHead, o = kHead + 14;
    expect_rejected(*ep, with(s, e + 0, 5.2), CAC_ERR_INVALID_ARG, "state x");
    expect_rejected(*ep, with(s, e + 1, -6), CAC_ERR_INVALID_ARG, "state y");
    expect_rejected(*ep, with(s, e + 2, 4), CAC_ERR_INVALID_ARG, "state yaw");
    expect_rejected(*ep, with(s, e + 7, 0.5), CAC_ERR_INVALID_ARG, "env_steps");
    expect_rejected(*ep, with(s, e + 8, 1), CAC_ERR_INVALID_ARG, "collided");
    expect_rejected(*ep, with(s, e + 11, 5.5), CAC_ERR_INVALID_ARG, "goal_x");
    expect_rejected(*ep, with(s, e + 13, 8), CAC_ERR_INVALID_ARG, "obstacles");
    expect_rejected(*ep, with(s, o + 5 * 2 + 2, 0), CAC_ERR_INVALID_ARG, "obstacle[2].length");
    expect_rejected(*ep, with(s, o + 5 * 4 + 3, -1), CAC_ERR_INVALID_ARG, "obstacle[4].width");
    expect_rejected(*ep, with(s, o + 5 * 1 + 0, 7), CAC_ERR_INVALID_ARG, "obstacle[1].x");
    expect_rejected(*ep, in_contact(s), CAC_ERR_INVALID_ARG, "contact");
    // In contact within another layout: the world must go back to this episode's layout.
    auto other = advanced("auv_pool", kAuv, 77, 3);
    const std::vector<double> foreign = state_of(*other);
    ASSERT_NE(foreign[o], s[o]);
    expect_rejected(*ep, in_contact(foreign), CAC_ERR_INVALID_ARG, "contact");
    // The vehicle against a wall (inside the pool, the hull poking into the wall).
    std::vector<double> at_wall = with(with(s, e + 0, 4.9), e + 1, 0.0);
    expect_rejected(*ep, with(at_wall, e + 2, 0.0), CAC_ERR_INVALID_ARG, "contact");
    // A state of another obstacle count is another size.
    auto fewer = advanced("auv_pool", "max_steps=25;obstacles=3", 1, 2);
    expect_rejected(*ep, state_of(*fewer), CAC_ERR_SIZE_MISMATCH, "len");

    EXPECT_EQ(0, std::memcmp(auv.ranges(), ranges.data(), ranges.size() * sizeof(double)));
    expect_same_trace(run(*ep, 8, 60), ref);
}

// A host system of one value x in [-1, 1], moved by the action; its set callback refuses
// anything outside that range.
struct Line {
    double x = 0;
};
int line_reset(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    auto *l = static_cast<Line *>(user);
    l->x = double(seed % 100) / 200.0;
    *obs = float(l->x);
    *barrier = float(1 - l->x * l->x);
    *lyapunov = float(l->x * l->x);
    return 0;
}
int line_step(void *user, const float *action, float *obs, float *barrier, float *lyapunov,
              int *terminated, int *goal) {
    auto *l = static_cast<Line *>(user);
    l->x += 0.1 * double(*action);
    *obs = float(l->x);
    *barrier = float(1 - l->x * l->x);
    *lyapunov = float(l->x * l->x);
    *terminated = std::abs(l->x) > 1;
    *goal = 0;
    return 0;
}
int line_get(void *user, double *state) {
    *state = static_cast<Line *>(user)->x;
    return 0;
}
int line_set(void *user, const double *state, float *obs, float *barrier, float *lyapunov) {
    if (std::abs(*state) > 1) return 1;
    const Line l{*state};
    static_cast<Line *>(user)->x = l.x;
    *obs = float(l.x);
    *barrier = float(1 - l.x * l.x);
    *lyapunov = float(l.x * l.x);
    return 0;
}

cac_status status_of(const std::function<void()> &f) {
    try {
        f();
    } catch (const Error &e) {
        return e.code();
    }
    return CAC_OK;
}

TEST(EnvStateHost, CallbacksRoundTripAndRejections) {
    Line line;
    cac_env_callbacks cb{};
    cb.obs_dim = cb.act_dim = cb.n_barriers = 1;
    cb.max_episode_steps = 50;
    cb.reset = line_reset;
    cb.step = line_step;
    Episode ep(make_custom_env(cb, &line), 3, 0.1, 0.1);
    float obs = 0;
    ep.reset(&obs);
    double buf[kHead + 1] = {0};
    EXPECT_EQ(ep.state_size(), 0u);
    EXPECT_EQ(status_of([&] { ep.get_state(buf); }), CAC_ERR_BAD_STATE);
    EXPECT_EQ(status_of([&] { ep.set_state(buf, kHead + 1, &obs); }), CAC_ERR_BAD_STATE);

    cac_env_state_callbacks sc{1, line_get, line_set};
    cac_env_state_callbacks no_get{1, nullptr, line_set}, empty{0, line_get, line_set};
    EXPECT_EQ(status_of([&] { set_state_callbacks(ep.env(), no_get); }), CAC_ERR_NULL_ARG);
    EXPECT_EQ(status_of([&] { set_state_callbacks(ep.env(), empty); }), CAC_ERR_INVALID_ARG);
    EXPECT_EQ(ep.state_size(), 0u);  // a refused installation installs nothing
    auto cartpole = make_builtin("cartpole", nullptr, 1);
    EXPECT_EQ(status_of([&] { set_state_callbacks(cartpole->env(), sc); }), CAC_ERR_BAD_STATE);

    set_state_callbacks(ep.env(), sc);
    ASSERT_EQ(ep.state_size(), kHead + 1);
    const float a = 1;
    ep.step(&a, &obs);
    ep.get_state(buf);
    EXPECT_EQ(buf[0], 3.0);  // the host kind's tag
    EXPECT_EQ(buf[kHead], line.x);
    std::vector<float> ref;
    for (int k = 0; k < 5; ++k) {
        ep.step(&a, &obs);
        ref.push_back(obs);
    }
    ep.set_state(buf, kHead + 1, &obs);
    EXPECT_EQ(line.x, buf[kHead]);
    EXPECT_EQ(ep.steps(), 1u);
    for (int k = 0; k < 5; ++k) {
        ep.step(&a, &obs);
        EXPECT_TRUE(same_bits(obs, ref[size_t(k)])) << k;
    }
    // The host refuses x = 2: INVALID_ARG, and the library side keeps its state.
    std::vector<double> bad(buf, buf + kHead + 1);
    bad[kHead] = 2.0;
    expect_rejected(ep, bad, CAC_ERR_INVALID_ARG, "set_state callback rejected");
}

TEST(EnvStateClock, RestartClockGoesPastMaxSteps) {
    auto ep = make_builtin("cartpole", "max_steps=5", 1);
    std::vector<float> obs(4);
    // Upright and at rest with zero force stays exactly there: no termination.
    std::vector<double> s = state_of(*advanced("cartpole", "max_steps=5", 1, 1));
    for (int i = 0; i < 4; ++i) s[kHead + i] = 0.0;
    s[2] = 1;  // running
    s[3] = 0;  // steps
    ep->set_state(s.data(), s.size(), obs.data());
    const float a = 0;
    for (int k = 0; k < 4; ++k) EXPECT_FALSE(ep->step(&a, obs.data()).truncated);
    EXPECT_EQ(ep->steps(), 4u);
    ep->restart_clock();
    EXPECT_EQ(ep->steps(), 0u);
    for (int k = 0; k < 4; ++k) EXPECT_FALSE(ep->step(&a, obs.data()).truncated);
    EXPECT_TRUE(ep->step(&a, obs.data()).truncated);  // 5 steps since the restart
    EXPECT_FALSE(ep->running());
    EXPECT_EQ(ep->steps(), 5u);
    // The control: without the restart the fifth step truncates.
    ep->set_state(s.data(), s.size(), obs.data());
    for (int k = 0; k < 4; ++k) ep->step(&a, obs.data());
    EXPECT_TRUE(ep->step(&a, obs.data()).truncated);
}

}  // namespace
}  // namespace sim
}  // namespace cac
