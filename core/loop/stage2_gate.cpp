#include "core/loop/stage2_gate.h"

#include "core/common/error.h"

namespace cac {

Stage2Gate::Stage2Gate(Agent &agent, sim::Episode &env, int stage) : agent_(agent), env_(env) {
    if (stage != 2 || agent.config().stage2_gate <= 0) return;
    state_size_ = env.state_size();
    if (state_size_ == 0)
        fail(CAC_ERR_BAD_STATE,
             "options: key 'stage2_gate' needs an environment whose state can be saved and "
             "restored (a host environment needs cac_env_set_state_callbacks); set "
             "stage2_gate=0");
    episodes_ = uint32_t(agent.config().stage2_gate);
    starts_.resize(size_t(episodes_) * state_size_);
    training_.resize(state_size_);
    obs_.resize(env.obs_dim());
    next_obs_.resize(env.obs_dim());
    action_.resize(env.act_dim());
}

void Stage2Gate::begin(float *obs) {
    env_.get_state(training_.data());
    // The test starts come from the training stream's state, hashed, so they differ between
    // training seeds but are not the next training episodes' starts.
    uint64_t seed = 0x5354414745324741ULL;  // "STAGE2GA"
    for (int k = 4; k < 12; ++k) seed = splitmix64(seed) ^ uint64_t(training_[size_t(k)]);
    env_.reseed(splitmix64(seed));
    for (uint32_t k = 0; k < episodes_; ++k) {
        env_.reset(obs_.data());
        env_.get_state(&starts_[size_t(k) * state_size_]);
    }
    env_.set_state(training_.data(), state_size_, obs);
    agent_.save_actor(accepted_);
    accepted_safe_ = safe_episodes(episodes_);
    env_.set_state(training_.data(), state_size_, obs);
}

void Stage2Gate::check(float *obs) {
    env_.get_state(training_.data());
    const uint32_t safe = safe_episodes(episodes_ - accepted_safe_);
    env_.set_state(training_.data(), state_size_, obs);
    GateCounters &c = agent_.gate_counters();
    ++c.tests;
    if (safe >= accepted_safe_) {
        accepted_safe_ = safe;
        agent_.save_actor(accepted_);
    } else {
        ++c.rejections;
        agent_.restore_actor(accepted_);
    }
}

uint32_t Stage2Gate::safe_episodes(uint32_t allowed) {
    uint32_t safe = 0, failed = 0;
    for (uint32_t k = 0; k < episodes_ && failed <= allowed; ++k)
        if (safe_episode(k))
            ++safe;
        else
            ++failed;
    return safe;
}

bool Stage2Gate::safe_episode(uint32_t k) {
    env_.set_state(&starts_[size_t(k) * state_size_], state_size_, obs_.data());
    for (;;) {
        agent_.act(obs_.data(), true, action_.data());
        const sim::StepInfo info = env_.step(action_.data(), next_obs_.data());
        if (info.unsafe || info.collided) return false;
        if (info.terminated || info.truncated) return true;
        obs_.swap(next_obs_);
    }
}

}  // namespace cac
