// restrict_critic=frozen: the restriction's g1 and the step check read stage 1's safety
// critic, frozen when stage 2 begins, while the training critic (the certificate) moves on;
// the frozen copy survives checkpoints and follows the key.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "agent_fixtures.h"
#include "core/common/error.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

const std::string kFrozen = std::string(kSmall) + ";restrict_critic=frozen";

// A batch of observations and reparameterisation noise for actor_objective.
struct Probe {
    std::vector<float> obs, eps;
};

Probe make_probe() {
    const int B = 6;  // kSmall's batch
    Probe p{std::vector<float>(size_t(B) * kObs), std::vector<float>(size_t(B) * kAct)};
    Rng rng(5);
    for (auto &v : p.obs) v = float(rng.uniform(-1, 1));
    for (auto &v : p.eps) v = float(rng.normal());
    return p;
}

// An agent of `options` trained 20 steps in stage 1, then `stage2_steps` in stage 2; the
// stage-1 safety twins go to `stage1_q1`.
std::unique_ptr<Agent> trained(const std::string &options, int stage2_steps, Floats stage1_q1[2]) {
    auto a = make_agent(options.c_str(), 31);
    fill(*a, 120, 4);
    for (int i = 0; i < 20; ++i) a->gradient_step();
    for (int k = 0; k < 2; ++k) stage1_q1[k] = a->safety_critic().params[k];
    a->set_stage(2);
    for (int i = 0; i < stage2_steps; ++i) a->gradient_step();
    return a;
}

// J1 and its actor gradient as the restriction computes them.
double safety_objective(Agent &a, const Probe &p, Floats *grad) {
    return a.actor_objective(p.obs.data(), p.eps.data(), 0, grad);
}

// The same agent reading the safety twins `q1` through the live path: a round trip with
// the twins overwritten and restrict_critic=live.
std::unique_ptr<Agent> live_with_critic(const Agent &a, const Floats q1[2]) {
    auto b = round_trip(a);
    TwinCritic &c = b->safety_critic_for_test();
    for (int k = 0; k < 2; ++k) {
        c.params[k] = q1[k];
        c.transposed_fresh[k] = false;
    }
    b->set_options("restrict_critic=live");  // also publishes the twins to the queries
    return b;
}

// Whether a's restriction reads the safety twins q1: J1 and g1 equal (bitwise) those of the
// same agent with q1 as its training twins.
void expect_restriction_reads(Agent &a, const Floats q1[2], const char *what) {
    const Probe p = make_probe();
    Floats g_a, g_q1;
    const double j = safety_objective(a, p, &g_a);
    auto ref = live_with_critic(a, q1);
    EXPECT_EQ(j, safety_objective(*ref, p, &g_q1)) << what;
    EXPECT_EQ(g_a, g_q1) << what;
}

TEST(RestrictCritic, StageTwoGradientReadsStageOnesCritic) {
    Floats stage1_q1[2];
    auto a = trained(kFrozen, 60, stage1_q1);
    ASSERT_NE(a->safety_critic().params[0], stage1_q1[0]) << "Q1 did not train in stage 2";
    expect_restriction_reads(*a, stage1_q1, "stage 1's twins");
    // The training critic gives another J1 and g1, so the comparison above can fail.
    const Probe p = make_probe();
    Floats g_frozen, g_live;
    const double j_frozen = safety_objective(*a, p, &g_frozen);
    auto live = live_with_critic(*a, a->safety_critic().params);
    EXPECT_NE(j_frozen, safety_objective(*live, p, &g_live));
    EXPECT_NE(g_frozen, g_live);
}

TEST(RestrictCritic, LiveIsTheDefaultAndReadsTheTrainingCritic) {
    Floats stage1_q1[2];
    auto a = trained(kSmall, 60, stage1_q1);
    EXPECT_EQ(a->config().restrict_critic, RestrictCritic::Live);
    expect_restriction_reads(*a, a->safety_critic().params, "the training twins");
}

// The step check with restrict_check=stage1 and no tolerance, recomputed from outside with
// the frozen twins: no accepted step lowers the batch's frozen-critic safety below both the
// step's start and the stage-1 policy, as the training critic measures it for the default.
TEST(RestrictCritic, StepCheckReadsTheFrozenCritic) {
    const std::string opts =
        kFrozen + ";lr_actor_stage2=0.05;restrict_tolerance=0;restrict_check=stage1";
    Floats stage1_q1[2];
    auto a = trained(opts, 0, stage1_q1);
    const auto [violations, moved] =
        count_check_violations(*a, a->actor_params(), true, stage1_q1, 150);
    EXPECT_EQ(violations, 0);
    EXPECT_GT(a->check_counters().backtracks, 0u);
    EXPECT_GT(moved, 10) << "the check should not refuse every step";
}

TEST(RestrictCritic, CheckpointsKeepTheFrozenCritic) {
    Floats stage1_q1[2];
    auto a = trained(kFrozen, 40, stage1_q1);
    auto b = round_trip(*a);
    EXPECT_TRUE(b->same_state(*a));
    const Probe p = make_probe();
    Floats ga, gb;
    EXPECT_EQ(safety_objective(*a, p, &ga), safety_objective(*b, p, &gb));
    EXPECT_EQ(ga, gb);
    // Resuming continues bit-exactly.
    for (int i = 0; i < 10; ++i) {
        a->gradient_step();
        b->gradient_step();
    }
    EXPECT_TRUE(b->same_state(*a));
    // A stage-2 file whose frozen twins are cut off, or that says it has none, is refused.
    const std::vector<uint8_t> payload = payload_of(*a);
    const size_t twins = 2 * (sizeof(uint64_t) + sizeof(float) * stage1_q1[0].size());
    const std::vector<uint8_t> cut(payload.begin(), payload.end() - long(twins));
    std::vector<uint8_t> none = cut;
    const uint64_t zero = 0;
    std::memcpy(none.data() + none.size() - sizeof zero, &zero, sizeof zero);
    const std::vector<uint8_t> *bad_files[] = {&cut, &none};
    for (const std::vector<uint8_t> *bad : bad_files) {
        try {
            Agent::load(bad->data(), bad->size());
            ADD_FAILURE() << "a stage-2 file without its frozen critic loaded";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_FORMAT) << e.what();
            if (bad == &none) {
                EXPECT_NE(std::string(e.what()).find("frozen safety critic"), std::string::npos)
                    << e.what();
            }
        }
    }
}

TEST(RestrictCritic, TheKeyTakesAndDropsTheCopy) {
    // Set during stage 2, the key freezes the critic of that moment.
    Floats stage1_q1[2];
    auto a = trained(kSmall, 30, stage1_q1);
    Floats at_switch[2] = {a->safety_critic().params[0], a->safety_critic().params[1]};
    a->set_options("restrict_critic=frozen");
    for (int i = 0; i < 30; ++i) a->gradient_step();
    expect_restriction_reads(*a, at_switch, "the twins when the key was set");
    // Set back to live, it reads the training critic again and the file drops the copy.
    const size_t frozen_bytes = payload_of(*a).size();
    a->set_options("restrict_critic=live");
    expect_restriction_reads(*a, a->safety_critic().params, "live again");
    // The options text says "live" for "frozen"; the copy's flag and twins are gone.
    const size_t twins = 2 * (sizeof(uint64_t) + sizeof(float) * at_switch[0].size());
    EXPECT_EQ(frozen_bytes - payload_of(*a).size(), 2 + sizeof(uint64_t) + twins);
}

TEST(RestrictCritic, StageOneAgentsHoldNoCopyUntilStageTwo) {
    auto a = make_agent(kFrozen.c_str(), 8);
    fill(*a, 40, 2);
    for (int i = 0; i < 5; ++i) a->gradient_step();
    auto b = round_trip(*a);  // a stage-1 file of the key: no twins
    EXPECT_TRUE(b->same_state(*a));
    // One that says it has them is refused.
    std::vector<uint8_t> claims = payload_of(*a);
    const uint64_t one = 1;
    std::memcpy(claims.data() + claims.size() - sizeof one, &one, sizeof one);
    try {
        Agent::load(claims.data(), claims.size());
        ADD_FAILURE() << "a stage-1 file with a frozen critic loaded";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_FORMAT) << e.what();
        EXPECT_NE(std::string(e.what()).find("does not match the stage"), std::string::npos)
            << e.what();
    }
    const Floats q1[2] = {b->safety_critic().params[0], b->safety_critic().params[1]};
    b->set_stage(2);
    for (int i = 0; i < 20; ++i) b->gradient_step();
    expect_restriction_reads(*b, q1, "the twins when stage 2 began");
}

// The certificate is the training critic: queries and the exported file read it, not the
// copy.
TEST(RestrictCritic, QueriesAndExportsReadTheTrainingCritic) {
    Floats stage1_q1[2];
    auto a = trained(kFrozen, 60, stage1_q1);
    auto live = live_with_critic(*a, a->safety_critic().params);
    auto old = live_with_critic(*a, stage1_q1);
    const Probe p = make_probe();
    const size_t n = p.obs.size() / kObs;
    std::vector<float> act(n * kAct, 0.25f);
    std::vector<Safety> qa(n), ql(n), qo(n), qe(n);
    a->query_safety(n, p.obs.data(), act.data(), qa.data());
    live->query_safety(n, p.obs.data(), act.data(), ql.data());
    old->query_safety(n, p.obs.data(), act.data(), qo.data());
    std::vector<uint8_t> cert;
    a->export_to(cert);
    auto served = Agent::load_file(cert);
    ASSERT_TRUE(served->serving());
    served->query_safety(n, p.obs.data(), act.data(), qe.data());
    int differ = 0;
    for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(qa[i].value, ql[i].value) << i;
        EXPECT_EQ(qa[i].value, qe[i].value) << i;
        differ += qa[i].value != qo[i].value;
    }
    EXPECT_GT(differ, 0) << "the training critic did not move from stage 1's";
}

}  // namespace
}  // namespace cac
