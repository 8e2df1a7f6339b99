// The stage-2 step check (restrict_check, core/agent_config.h). The restricted direction e
// keeps e.g1 >= c, which guards the safety loss J1 only to first order: an Adam step of the
// usual size can still lower the batch's safety a lot. The check measures J1 again on the same
// batch and noise after the step and halves the step until it passes.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/agent.h"
#include "core/copy.h"
#include "core/critic_input.h"

namespace cac {

double Agent::batch_safety_loss_before(float alpha) const {
    // actor_gradients left Q1 of both twins at (s, pi(s)) in critic_[0].q and log pi in logp_,
    // for the parameters of the step's start: the same sums batch_safety_loss takes.
    const TwinCritic &c = critic_[0];
    const int B = config_.batch;
    const float alpha_f = config_.g1_critic_only ? 0.0f : alpha;
    double loss = 0;
    for (int j = 0; j < B; ++j) loss += double(alpha_f) * logp_[j] - std::min(c.q[0][j], c.q[1][j]);
    return loss / B;
}

void Agent::check_forward(int, int twin) {
    TwinCritic &c = critic_[0];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), chk_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.params[twin].data(), c.ws[twin], B);
    std::memcpy(chk_q_[twin].data(), c.ws[twin].output(), sizeof(float) * B);
}

double Agent::batch_safety_loss(const float *params, float alpha) {
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    std::memcpy(actor_ws_.input(), b_obs_.data(), sizeof(float) * O * B);
    mlp_forward(actor_layout_, params, actor_ws_, B);
    squashed_sample_n(actor_ws_.output(), A, B, eps_.data(), chk_samples_.data(), chk_logp_.data());
    for (size_t i = 0; i < chk_samples_.size(); ++i) chk_act_[i] = chk_samples_[i].action;
    run_twins(1, &Agent::check_forward);
    const float alpha_f = config_.g1_critic_only ? 0.0f : alpha;
    double loss = 0;
    for (int j = 0; j < B; ++j)
        loss += double(alpha_f) * chk_logp_[j] - std::min(chk_q_[0][j], chk_q_[1][j]);
    return loss / B;
}

void Agent::check_actor_step(float alpha) {
    double limit = batch_safety_loss_before(alpha);
    if (config_.restrict_check == RestrictCheck::Stage1 && !actor_stage1_.empty())
        limit = std::max(limit, batch_safety_loss(actor_stage1_.data(), alpha));
    limit += config_.restrict_tolerance * config_.v_max();
    const size_t n = actor_params_.size();
    float *p = actor_params_.data();
    const float *start = actor_start_.data();
    for (int k = 0;; ++k) {
        // A non-finite loss fails the comparison: such a step is never kept.
        if (batch_safety_loss(p, alpha) <= limit) return;
        if (k == config_.restrict_backtracks) break;
        for (size_t i = 0; i < n; ++i) p[i] = start[i] + 0.5f * (p[i] - start[i]);
        ++check_counters_.backtracks;
    }
    copy_floats(p, start, n);
    ++check_counters_.rejected;
}

}  // namespace cac
