// The stage-2 step check (restrict_check, core/rl/agent_config.h). The restricted direction e
// keeps e.g1 >= c, which guards J1 only to first order: an Adam step of the usual size can
// still lower the batch's safety a lot. The check measures the safety of the deterministic
// policy on the step's batch, -mean min_k Q1_k(s, pi_det(s)), the certificate's own value,
// after the step, and halves the step until it passes. Not J1 with its entropy term: a
// policy could otherwise buy a lower Q1 with more entropy.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/common/copy.h"
#include "core/nn/critic_input.h"
#include "core/rl/agent.h"

namespace cac {

void Agent::check_forward(int, int twin) {
    TwinCritic &c = critic_[0];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), chk_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.params[twin].data(), c.ws[twin], B);
    std::memcpy(chk_q_[twin].data(), c.ws[twin].output(), sizeof(float) * B);
}

double Agent::batch_safety_loss(const float *params) {
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    std::memcpy(actor_ws_.input(), b_obs_.data(), sizeof(float) * O * B);
    mlp_forward(actor_layout_, params, actor_ws_, B);
    const float *out = actor_ws_.output();
    for (int j = 0; j < B; ++j)
        for (int k = 0; k < A; ++k)
            chk_act_[size_t(j) * A + k] = std::tanh(out[size_t(j) * 2 * A + k]);
    run_twins(1, &Agent::check_forward);
    double loss = 0;
    for (int j = 0; j < B; ++j) loss -= std::min(chk_q_[0][j], chk_q_[1][j]);
    return loss / B;
}

void Agent::check_actor_step() {
    const double tol = config_.restrict_tolerance * config_.v_max();
    const size_t n = actor_params_.size();
    float *p = actor_params_.data();
    const float *start = actor_start_.data();
    // The stage-1 reference alone often admits the step; J1 at the step's start is only
    // needed when it does not.
    const bool stage1 = config_.restrict_check == RestrictCheck::Stage1 && !actor_stage1_.empty();
    const double ref1 = stage1 ? batch_safety_loss(actor_stage1_.data()) : 0.0;
    bool have_start = false;
    double ref_start = 0.0;
    for (int k = 0;; ++k) {
        const double loss = batch_safety_loss(p);
        // A non-finite loss fails every comparison: such a step is never kept.
        if (stage1 && loss <= ref1 + tol) return;
        if (!have_start) {
            ref_start = batch_safety_loss(start);
            have_start = true;
        }
        if (loss <= ref_start + tol) return;
        if (k == config_.restrict_backtracks) break;
        for (size_t i = 0; i < n; ++i) p[i] = start[i] + 0.5f * (p[i] - start[i]);
        ++check_counters_.backtracks;
    }
    copy_floats(p, start, n);
    ++check_counters_.rejected;
}

}  // namespace cac
