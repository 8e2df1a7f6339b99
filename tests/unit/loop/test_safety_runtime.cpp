// The agent's safety runtime: exported certificate files answer like the agent they came
// from and refuse training; the calibration is saved and decides `certified`; the shield
// returns the certified point nearest the nominal action on its segment; certification
// brings the certificate to the policy's Monte Carlo return.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "core/common/error.h"
#include "core/common/serialize.h"
#include "core/loop/calibrate.h"
#include "core/loop/certify.h"
#include "core/rl/agent.h"
#include "sim/registry.h"

namespace cac {
namespace {

constexpr int kObs = 3, kAct = 2;

std::unique_ptr<Agent> trained_agent(const char *options) {
    auto a = std::make_unique<Agent>(kObs, kAct, parse_agent_config(options, kObs, kAct), 11);
    Rng rng(5);
    for (int i = 0; i < 64; ++i) {
        float o[kObs], o2[kObs], act[kAct], h[1], h2[1];
        for (auto &v : o) v = float(rng.uniform(-1, 1));
        for (auto &v : act) v = float(rng.uniform(-1, 1));
        for (int k = 0; k < kObs; ++k) o2[k] = o[k] + 0.1f * act[k % kAct];
        h[0] = 1 - o[0] * o[0];
        h2[0] = 1 - o2[0] * o2[0];
        a->observe(Transition{o, act, o2, h, h2, 1, 0.0f, 0.0f, false});
    }
    for (int i = 0; i < 20; ++i) a->gradient_step();
    return a;
}

const char *kSmall = "actor_hidden=16,16;critic_hidden=16,16;batch=8;buffer=500;warmup=0";

std::unique_ptr<Agent> exported_copy(const Agent &a) {
    std::vector<uint8_t> file;
    a.export_to(file);
    return Agent::load_file(file);
}

std::vector<float> random_rows(size_t n, int width, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> v(n * size_t(width));
    for (auto &x : v) x = float(rng.uniform(-1.5, 1.5));
    return v;
}

Calibration threshold_at(double t) {
    Calibration c;
    c.present = true;
    c.states = 1000;
    c.threshold = t;
    c.confidence = 0.95;
    c.epsilon = 0.01;
    return c;
}

TEST(SafetyExport, AnswersBitIdenticallyAndRefusesTraining) {
    for (const char *precision : {"query_precision=float", "query_precision=half"}) {
        const std::string options = std::string(kSmall) + ";" + precision;
        auto a = trained_agent(options.c_str());
        a->set_calibration(threshold_at(0.3));
        auto e = exported_copy(*a);
        ASSERT_TRUE(e->serving());
        const size_t n = 300;
        const std::vector<float> obs = random_rows(n, kObs, 1), act = random_rows(n, kAct, 2);
        std::vector<Safety> sa(n), se(n);
        for (const float *actions : {static_cast<const float *>(nullptr), act.data()}) {
            a->query_safety(n, obs.data(), actions, sa.data());
            e->query_safety(n, obs.data(), actions, se.data());
            for (size_t i = 0; i < n; ++i) {
                ASSERT_EQ(std::memcmp(&sa[i].value, &se[i].value, sizeof(float)), 0) << i;
                ASSERT_EQ(std::memcmp(&sa[i].certificate, &se[i].certificate, sizeof(float)), 0);
                ASSERT_EQ(sa[i].certified, se[i].certified) << precision << i;
            }
        }
        for (size_t i = 0; i < 50; ++i) {
            float x[kAct], y[kAct], sx[kAct], sy[kAct];
            a->act(&obs[i * kObs], true, x);
            e->act(&obs[i * kObs], true, y);
            ASSERT_EQ(std::memcmp(x, y, sizeof x), 0);
            a->act(&obs[i * kObs], false, x);  // the RNG state travels with the file
            e->act(&obs[i * kObs], false, y);
            ASSERT_EQ(std::memcmp(x, y, sizeof x), 0);
            ShieldResult ra, re;
            a->shield(&obs[i * kObs], &act[i * kAct], sx, &ra);
            e->shield(&obs[i * kObs], &act[i * kAct], sy, &re);
            ASSERT_EQ(std::memcmp(sx, sy, sizeof sx), 0);
            ASSERT_EQ(ra.intervened, re.intervened);
        }
        EXPECT_EQ(e->calibration().threshold, 0.3);
        // Training calls and saving a checkpoint are refused with BAD_STATE.
        const auto refused = [](auto &&call) {
            try {
                call();
            } catch (const Error &err) {
                return err.code() == CAC_ERR_BAD_STATE;
            }
            return false;
        };
        EXPECT_TRUE(refused([&] { e->set_stage(2); }));
        EXPECT_TRUE(refused([&] { e->gradient_step(); }));
        float o[kObs] = {0, 0, 0}, u[kAct] = {0, 0}, h[1] = {1};
        EXPECT_TRUE(refused([&] { e->observe(Transition{o, u, o, h, h, 1, 0, 0, false}); }));
        std::vector<uint8_t> bytes;
        EXPECT_TRUE(refused([&] { e->save(bytes); }));
        // An exported agent exports the same file again.
        std::vector<uint8_t> f1, f2;
        a->export_to(f1);
        e->export_to(f2);
        EXPECT_EQ(f1, f2);
        std::vector<uint8_t> full;
        a->save(full);
        EXPECT_LT(f1.size(), full.size() / 4);
    }
}

TEST(SafetyCalibration, SavedWithCheckpointsAndDecidesCertified) {
    auto a = trained_agent(kSmall);
    const size_t n = 200;
    const std::vector<float> obs = random_rows(n, kObs, 3);
    std::vector<Safety> s(n);
    a->query_safety(n, obs.data(), nullptr, s.data());
    // A threshold in the middle of the answers: certified must follow it, not 1 - epsilon.
    std::vector<float> certs;
    for (const Safety &x : s) certs.push_back(x.certificate);
    std::sort(certs.begin(), certs.end());
    const double t = certs[n / 2];
    a->set_calibration(threshold_at(t));
    a->query_safety(n, obs.data(), nullptr, s.data());
    size_t certified = 0;
    for (const Safety &x : s) {
        EXPECT_EQ(x.certified, double(x.certificate) >= t);
        certified += x.certified;
    }
    EXPECT_GT(certified, 0u);
    EXPECT_LT(certified, n);
    std::vector<uint8_t> file;
    a->save(file);
    auto b = Agent::load_file(file);
    EXPECT_TRUE(b->calibration().present);
    EXPECT_EQ(b->calibration().threshold, t);
    EXPECT_TRUE(b->same_state(*a));
    // A version-1 payload (before calibration existed) loads uncalibrated. Version 3 ends
    // with the step check's record: a flag, the stage-1 actor in stage 2, two counters;
    // version 4 with the gate's two counters after it, version 5 with the environment
    // trained in (a length and its bytes).
    const uint8_t *payload;
    size_t size;
    unwrap_file(kFileKindAgent, file, &payload, &size);
    const size_t check_bytes = 8 + 2 * 8 +
                               (a->stage1_actor().empty() ? 0 : 8 + 4 * a->stage1_actor().size()) +
                               sizeof(GateCounters) + 8 + a->trained_env().size();
    size -= check_bytes;
    constexpr size_t kCalibrationBytes = 1 + 5 * 4 + 5 * 8;
    EXPECT_TRUE(Agent::load(payload, size, 2)->calibration().present);
    auto old = Agent::load(payload, size - kCalibrationBytes, 1);
    EXPECT_FALSE(old->calibration().present);
    // A NaN threshold in a file is refused.
    std::vector<uint8_t> bad(payload, payload + size);
    const double nan = std::nan("");
    std::memcpy(&bad[size - kCalibrationBytes + 1 + 5 * 4 + 8], &nan, sizeof nan);
    try {
        Agent::load(bad.data(), bad.size(), 2);
        ADD_FAILURE() << "a NaN threshold loaded";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_FORMAT);
    }
}

// One row through the shield: the clamped nominal action, the shield's answer, the policy's
// own action at that state, and the certificate of each.
struct ShieldRow {
    float nominal[kAct], out[kAct], pi[kAct];
    ShieldResult r;
    Safety nominal_s, out_s, pi_s;
};

// The shield tests' setting: a small trained agent, 400 random states and nominal actions,
// and the sorted certificates of those pairs (to place thresholds among them).
struct ShieldCase {
    static constexpr size_t n = 400;
    std::unique_ptr<Agent> a = trained_agent(kSmall);
    std::vector<float> obs = random_rows(n, kObs, 7), nom = random_rows(n, kAct, 8);
    std::vector<float> certs;
    ShieldCase() {
        std::vector<Safety> s(n);
        a->query_safety(n, obs.data(), nom.data(), s.data());
        for (const Safety &x : s) certs.push_back(x.certificate);
        std::sort(certs.begin(), certs.end());
    }
    ShieldRow row(size_t i) const {
        const float *o = &obs[i * kObs];
        ShieldRow x;
        for (int k = 0; k < kAct; ++k) x.nominal[k] = std::clamp(nom[i * kAct + k], -1.0f, 1.0f);
        a->shield(o, &nom[i * kAct], x.out, &x.r);
        a->deterministic_action(o, x.pi);
        a->query_safety(1, o, x.nominal, &x.nominal_s);
        a->query_safety(1, o, x.out, &x.out_s);
        a->query_safety(1, o, x.pi, &x.pi_s);
        return x;
    }
};

bool same_action(const float *x, const float *y) {
    return std::memcmp(x, y, sizeof(float) * kAct) == 0;
}

TEST(SafetyShield, NearestCertifiedPointOnTheSegment) {
    ShieldCase c;
    c.a->set_calibration(threshold_at(c.certs[c.n / 2]));
    int kept = 0, bisected = 0, fell_back = 0;
    for (size_t i = 0; i < c.n; ++i) {
        const ShieldRow x = c.row(i);
        EXPECT_EQ(x.r.nominal_certificate, x.nominal_s.certificate);
        if (x.nominal_s.certified) {
            ++kept;
            EXPECT_FALSE(x.r.intervened);
            EXPECT_TRUE(same_action(x.out, x.nominal));
        } else if (!x.pi_s.certified) {
            ++fell_back;
            EXPECT_TRUE(same_action(x.out, x.pi));
        } else {
            ++bisected;
            EXPECT_TRUE(x.r.intervened);
            EXPECT_TRUE(x.out_s.certified);
            EXPECT_EQ(x.r.applied_certificate, x.out_s.certificate);
            // out lies on the segment from pi to the nominal action...
            double lambda = -1;
            for (int k = 0; k < kAct; ++k)
                if (std::abs(x.nominal[k] - x.pi[k]) > 1e-3f)
                    lambda = (x.out[k] - x.pi[k]) / (x.nominal[k] - x.pi[k]);
            ASSERT_GE(lambda, -1e-4);
            ASSERT_LE(lambda, 1.0);
            for (int k = 0; k < kAct; ++k)
                EXPECT_NEAR(x.out[k], x.pi[k] + lambda * (x.nominal[k] - x.pi[k]), 1e-4);
        }
    }
    EXPECT_GT(kept, 20);
    EXPECT_GT(bisected, 20);
    EXPECT_GE(fell_back, 0);
}

// shield_margin: an applied action other than the policy's always clears the threshold by
// the margin, and some nominal actions the threshold alone would keep are changed.
TEST(SafetyShield, MarginKeepsOtherActionsAboveTheThreshold) {
    ShieldCase c;
    const double threshold = c.certs[c.n / 2], margin = c.certs[3 * c.n / 4] - threshold;
    ASSERT_GT(margin, 0.0);
    c.a->set_calibration(threshold_at(threshold));
    c.a->set_options(("shield_margin=" + std::to_string(margin)).c_str());
    int changed_by_margin = 0;
    for (size_t i = 0; i < c.n; ++i) {
        const ShieldRow x = c.row(i);
        if (!same_action(x.out, x.pi)) {
            EXPECT_GE(double(x.out_s.certificate), threshold + margin - 1e-7) << "row " << i;
        }
        changed_by_margin += x.nominal_s.certified && x.r.intervened;
    }
    EXPECT_GT(changed_by_margin, 20);
}

// shield_gate=state: at a state whose V1 is not certified the answer is the policy's action
// whatever the nominal action's Q1; at a certified state the rule is the default one. Some
// rows must be ones where the default keeps a certified nominal action at an uncertified
// state, or the test could not tell the gate from the default.
TEST(SafetyShield, StateGateKeepsThePolicyAtUncertifiedStates) {
    ShieldCase c;
    c.a->set_calibration(threshold_at(c.certs[c.n / 2]));
    std::vector<ShieldRow> ungated;
    for (size_t i = 0; i < c.n; ++i) ungated.push_back(c.row(i));
    c.a->set_options("shield_gate=state");
    int gated = 0, same = 0;
    for (size_t i = 0; i < c.n; ++i) {
        const ShieldRow x = c.row(i);
        EXPECT_EQ(x.r.nominal_certificate, x.nominal_s.certificate);
        if (!x.pi_s.certified) {
            EXPECT_TRUE(same_action(x.out, x.pi)) << "row " << i;
            EXPECT_EQ(x.r.applied_certificate, x.pi_s.certificate);
            EXPECT_EQ(x.r.intervened, !same_action(x.pi, x.nominal));
            gated += !same_action(ungated[i].out, x.pi);
        } else {
            EXPECT_TRUE(same_action(x.out, ungated[i].out)) << "row " << i;
            ++same;
        }
    }
    EXPECT_GT(gated, 10);
    EXPECT_GT(same, 10);
}

// Discounted r1 of pi_det from the env's current state, 800 steps (tail weight 3e-4).
double mc_return(Agent &a, sim::Episode &env, float *obs) {
    double g = 0, w = 1;
    float act[1], next[4];
    for (int t = 0; t < 800; ++t) {
        a.deterministic_action(obs, act);
        env.restart_clock();
        const sim::StepInfo info = env.step(act, next);
        g += w * a.safety_reward_of(env.prev_barrier(), env.barrier(), env.n_barriers());
        w *= a.config().gamma;
        std::memcpy(obs, next, sizeof next);
        if (info.terminated) break;
    }
    return g;
}

TEST(SafetyCertify, CertificateReachesTheMonteCarloReturn) {
    // An untrained policy on the whole track: most states fail within tens of steps, so the
    // returns spread over [0, V_max] and an untrained critic is far from them.
    Agent a(4, 1, parse_agent_config("actor_hidden=32,32;critic_hidden=64,64;batch=128", 4, 1), 3);
    auto env = sim::make_builtin("cartpole", "reset_scale=1;reset_velocity=0.5", 21);
    auto held = sim::make_builtin("cartpole", "reset_scale=1;reset_velocity=0.5", 99);
    const auto error = [&] {
        double sum = 0;
        float obs[4];
        for (int i = 0; i < 200; ++i) {
            held->reset(obs);
            Safety s;
            a.query_safety(1, obs, nullptr, &s);
            sum += std::abs(double(s.certificate) - mc_return(a, *held, obs) / a.config().v_max());
        }
        return sum / 200;
    };
    const double before = error();
    CertifyOptions opt = parse_certify_options("gradient_steps=3000", a.config().gamma);
    certify(a, *env, 200000, opt, nullptr, nullptr);
    const double after = error();
    EXPECT_GT(before, 0.1);
    EXPECT_LT(after, 0.04) << "before " << before;
    std::printf("mean |certificate - G/V_max|: %.4f before, %.4f after\n", before, after);
}

TEST(SafetyCalibrate, ThresholdIsConsistentWithTheOutcomes) {
    Agent a(4, 1, parse_agent_config("actor_hidden=32,32;critic_hidden=32,32;epsilon=0.2", 4, 1),
            4);
    auto env = sim::make_builtin("cartpole", "reset_scale=1", 5);
    const Calibration c = calibrate(a, *env, 2000, 20, 0.9);
    EXPECT_TRUE(c.present);
    EXPECT_EQ(c.states, 2000u);
    EXPECT_GT(c.unsafe, 0u);
    EXPECT_LT(c.unsafe, 2000u);
    EXPECT_LE(c.certified_unsafe, c.certified);
    if (c.certified > 0) {
        EXPECT_LE(c.risk_bound, 0.2);
    }
    EXPECT_TRUE(a.calibration().present);
    // Drawing again with the same seeds gives the same outcomes the threshold was chosen on.
    Agent b(4, 1, parse_agent_config("actor_hidden=32,32;critic_hidden=32,32;epsilon=0.2", 4, 1),
            4);
    auto env2 = sim::make_builtin("cartpole", "reset_scale=1", 5);
    const Outcomes o = draw_outcomes(b, *env2, 2000, 20);
    uint32_t unsafe = 0;
    for (uint8_t u : o.unsafe) unsafe += u;
    EXPECT_EQ(unsafe, c.unsafe);
    for (const char *bad : {"states", "horizon", "confidence"}) {
        try {
            if (!std::strcmp(bad, "states")) calibrate(a, *env, 10, 100, 0.9);
            if (!std::strcmp(bad, "horizon")) calibrate(a, *env, 200, 0, 0.9);
            if (!std::strcmp(bad, "confidence")) calibrate(a, *env, 200, 10, 1.0);
            ADD_FAILURE() << bad << " accepted";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
            EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
        }
    }
}

// A loaded file's numbers must be ones an agent could have made: NaN in any weight, moment,
// the temperature or the replay data, or an all-zero RNG state, is FORMAT, for checkpoints
// and certificate files alike.
TEST(SafetyFiles, NonFiniteNumbersAndAZeroRngAreRefused) {
    auto a = trained_agent(kSmall);
    const auto refused = [](std::vector<uint8_t> payload, size_t at, bool exported) {
        const float nan = std::nanf("");
        std::memcpy(&payload[at], &nan, sizeof nan);
        try {
            if (exported)
                Agent::load_export(payload.data(), payload.size());
            else
                Agent::load(payload.data(), payload.size());
        } catch (const Error &e) {
            return e.code() == CAC_ERR_FORMAT;
        }
        return false;
    };
    for (bool exported : {false, true}) {
        std::vector<uint8_t> file;
        if (exported)
            a->export_to(file);
        else
            a->save(file);
        const uint8_t *payload;
        size_t size;
        uint32_t kind, version;
        unwrap_any_file(file, &kind, &version, &payload, &size);
        const std::vector<uint8_t> p(payload, payload + size);
        // The payload starts: obs_dim, act_dim, options (u64 length + text), stage, RNG (32
        // bytes), the actor (u64 count + floats).
        uint64_t len;
        std::memcpy(&len, &p[16], 8);
        const size_t rng_at = 24 + size_t(len) + 8, actor_at = rng_at + 32 + 8;
        EXPECT_TRUE(refused(p, actor_at + 4 * 3, exported)) << "NaN in the actor";
        std::vector<uint8_t> zero_rng = p;
        std::memset(&zero_rng[rng_at], 0, 32);
        try {
            if (exported)
                Agent::load_export(zero_rng.data(), zero_rng.size());
            else
                Agent::load(zero_rng.data(), zero_rng.size());
            ADD_FAILURE() << "an all-zero RNG state loaded";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_FORMAT);
            EXPECT_NE(std::string(e.what()).find("random"), std::string::npos) << e.what();
        }
        // Every float position from the actor on, one at a time, sampled: NaN there is
        // refused, unless it falls on a count or a non-float field (those fail otherwise).
        int refused_count = 0, tried = 0;
        for (size_t at = actor_at; at + 4 <= p.size(); at += 4 * 97) {
            ++tried;
            refused_count += refused(p, at, exported);
        }
        EXPECT_GE(refused_count, tried * 9 / 10) << (exported ? "export" : "checkpoint");
    }
}

}  // namespace
}  // namespace cac
