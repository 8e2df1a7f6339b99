#include "core/loop/stage2_gate.h"

#include <algorithm>

#include "core/common/error.h"

namespace cac {

Stage2Gate::Stage2Gate(Agent &agent, sim::Episode &env, int stage, int64_t episodes)
    : agent_(agent), env_(env) {
    if (stage != 2 || episodes <= 0) return;
    state_size_ = env.state_size();
    if (state_size_ == 0)
        fail(CAC_ERR_BAD_STATE,
             "options: key 'stage2_gate' needs an environment whose state can be saved and "
             "restored (a host environment needs cac_env_set_state_callbacks); set "
             "stage2_gate=0");
    episodes_ = uint32_t(episodes);
    keep_goal_ = agent.config().stage2_gate_goal;
    collision_only_ = agent.config().stage2_gate_failure == GateFailure::Collision;
    restore_temperature_ = agent.config().stage2_gate_restore_temperature;
    floor_stage1_ = agent.config().stage2_gate_floor_stage1;
    redraw_ = uint64_t(agent.config().stage2_gate_redraw);
    backtracks_ = uint32_t(agent.config().stage2_gate_backtracks);
    if (backtracks_ > 0) candidate_.resize(agent.actor_params().size());
    starts_.resize(size_t(episodes_) * state_size_);
    training_.resize(state_size_);
    obs_.resize(env.obs_dim());
    next_obs_.resize(env.obs_dim());
    action_.resize(env.act_dim());
}

void Stage2Gate::begin(float *obs) {
    draw(obs);
}

void Stage2Gate::draw(float *obs) {
    env_.get_state(training_.data());
    try {
        draw_and_measure();
        env_.set_state(training_.data(), state_size_, obs);
    } catch (...) {
        restore_training(obs);
        throw;
    }
}

void Stage2Gate::draw_and_measure() {
    // The test starts come from the training stream's state, hashed, so they differ between
    // training seeds but are not the next training episodes' starts. That stream moves only
    // at a reset, so a redraw also mixes in its number.
    uint64_t seed = 0x5354414745324741ULL;  // "STAGE2GA"
    for (size_t k = sim::Episode::kStateRng; k < sim::Episode::kStateHeader; ++k)
        seed = splitmix64(seed) ^ uint64_t(training_[k]);
    if (draws_ > 0) seed = splitmix64(seed) ^ draws_;
    ++draws_;
    env_.reseed(splitmix64(seed));
    for (uint32_t k = 0; k < episodes_; ++k) {
        env_.reset(obs_.data());
        env_.get_state(&starts_[size_t(k) * state_size_]);
    }
    tests_since_draw_ = 0;
    agent_.save_actor(accepted_);
    accepted_count_ = run_tests(episodes_);
    // The first stage-2 call is given the stage-1 actor itself: nothing to compare.
    if (!floor_stage1_ || !agent_.has_stage1_actor() || agent_.actor_is_stage1() ||
        accepted_count_.safe == episodes_)
        return;
    TestCount stage1;
    try {
        agent_.use_stage1_actor();
        // Stage 1 is put back only with strictly more safe episodes than the given actor.
        stage1 = run_tests(episodes_ - accepted_count_.safe - 1);
    } catch (...) {
        agent_.restore_actor(accepted_, restore_temperature_);
        throw;
    }
    GateCounters &c = agent_.gate_counters();
    ++c.tests;
    if (stage1.safe > accepted_count_.safe) {
        ++c.rejections;
        accepted_count_ = stage1;
        agent_.save_actor(accepted_);
    } else {
        agent_.restore_actor(accepted_, restore_temperature_);
    }
}

void Stage2Gate::check(float *obs, bool last) {
    if (!passes(obs) && !backtrack(obs)) agent_.restore_actor(accepted_, restore_temperature_);
    // A redraw after the last test would only measure again what the next call measures.
    if (redraw_ > 0 && ++tests_since_draw_ >= redraw_ && !last) draw(obs);
}

bool Stage2Gate::passes(float *obs) {
    env_.get_state(training_.data());
    TestCount now;
    try {
        now = run_tests(episodes_ - accepted_count_.safe);
        env_.set_state(training_.data(), state_size_, obs);
    } catch (...) {
        // A failing environment ends the call on the accepted actor and, if it takes it back,
        // the training episode.
        agent_.restore_actor(accepted_, restore_temperature_);
        restore_training(obs);
        throw;
    }
    GateCounters &c = agent_.gate_counters();
    ++c.tests;
    if (!accepts(now)) {
        ++c.rejections;
        return false;
    }
    accepted_count_ = now;
    agent_.save_actor(accepted_);
    return true;
}

bool Stage2Gate::backtrack(float *obs) {
    if (backtracks_ == 0) return false;
    const Floats &trained = agent_.actor_params();
    std::copy(trained.begin(), trained.end(), candidate_.begin());
    float fraction = 1.0f;
    for (uint32_t k = 0; k < backtracks_; ++k) {
        fraction *= 0.5f;
        agent_.set_actor_between(accepted_.params, candidate_, fraction);
        if (passes(obs)) return true;
    }
    return false;
}

bool Stage2Gate::accepts(const TestCount &now) const {
    if (now.safe != accepted_count_.safe) return now.safe > accepted_count_.safe;
    return !keep_goal_ || now.goal >= accepted_count_.goal;
}

void Stage2Gate::restore_training(float *obs) noexcept {
    try {
        env_.set_state(training_.data(), state_size_, obs);
    } catch (...) {
        // The environment's own error is the one the caller reports.
    }
}

Stage2Gate::TestCount Stage2Gate::run_tests(uint32_t allowed_failures) {
    TestCount n;
    uint32_t failed = 0;
    for (uint32_t k = 0; k < episodes_ && failed <= allowed_failures; ++k) {
        const TestCount one = run_episode(k);
        n.safe += one.safe;
        n.goal += one.goal;
        failed += 1 - one.safe;
    }
    return n;
}

Stage2Gate::TestCount Stage2Gate::run_episode(uint32_t k) {
    env_.set_state(&starts_[size_t(k) * state_size_], state_size_, obs_.data());
    for (;;) {
        agent_.act(obs_.data(), true, action_.data());
        const sim::StepInfo info = env_.step(action_.data(), next_obs_.data());
        // Under stage2_gate_failure=collision an episode fails as cac_evaluate's collision_rate
        // counts it: contact, or an ending out of the safe set not at the goal.
        const bool failed = collision_only_ ? info.collided || (info.terminated && info.unsafe &&
                                                                !info.goal_reached)
                                            : info.collided || info.unsafe;
        if (failed) return TestCount{0, 0};
        if (info.terminated || info.truncated) return TestCount{1, info.goal_reached ? 1u : 0u};
        obs_.swap(next_obs_);
    }
}

}  // namespace cac
