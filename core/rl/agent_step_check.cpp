// The stage-2 step check (restrict_check, core/rl/agent_config.h). The restricted direction e
// keeps e.g1 >= c, which guards J1 only to first order: an Adam step of the usual size can
// still lower the batch's safety a lot. The check measures the safety of the deterministic
// policy on the step's batch, -mean min_k Q1_k(s, pi_det(s)), the certificate's own value
// (the frozen copy's with restrict_critic=frozen), after the step, and halves the step until
// it passes. Not J1 with its entropy term: a policy could otherwise buy a lower Q1 with more
// entropy. With restrict_trust the step must also keep the policy's actions on the batch near
// the stage-1 policy's, a bound that does not rely on Q1 being right about states the new
// policy leads to.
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
    mlp_forward(c.layout, restriction_params(0, twin), c.ws[twin], B);
    std::memcpy(chk_q_[twin].data(), c.ws[twin].output(), sizeof(float) * B);
}

void Agent::batch_actions(const float *params, float *act) {
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    std::memcpy(actor_ws_.input(), b_obs_.data(), sizeof(float) * O * B);
    mlp_forward(actor_layout_, params, actor_ws_, B);
    const float *out = actor_ws_.output();
    for (int j = 0; j < B; ++j)
        for (int k = 0; k < A; ++k) act[size_t(j) * A + k] = std::tanh(out[size_t(j) * 2 * A + k]);
}

double Agent::batch_safety_loss_of_actions() {
    const int B = config_.batch;
    run_twins(1, &Agent::check_forward);
    double loss = 0;
    for (int j = 0; j < B; ++j) loss -= std::min(chk_q_[0][j], chk_q_[1][j]);
    return loss / B;
}

double Agent::batch_distance_from_stage1(const float *act) const {
    double sq = 0;
    for (size_t i = 0; i < chk_ref_act_.size(); ++i) {
        const double d = double(act[i]) - chk_ref_act_[i];
        sq += d * d;
    }
    return std::sqrt(sq / double(chk_ref_act_.size()));
}

const float *Agent::start_actions(StepCheckRefs &refs) {
    if (!refs.have_start_actions) {
        batch_actions(actor_start_.data(), chk_start_act_.data());
        refs.have_start_actions = true;
    }
    return chk_start_act_.data();
}

double Agent::safety_at_start(StepCheckRefs &refs) {
    if (!refs.have_safety_start) {
        copy_floats(chk_act_.data(), start_actions(refs), chk_act_.size());
        refs.safety_start = batch_safety_loss_of_actions();
        refs.have_safety_start = true;
    }
    return refs.safety_start;
}

bool Agent::step_passes(StepCheckRefs &refs) {
    batch_actions(actor_params_.data(), chk_act_.data());
    if (refs.trust) {
        // Inside the radius, or no farther out than the step's start: a policy that another
        // batch shows outside may still move back or along the boundary. Written so that a
        // NaN action fails.
        const double d = batch_distance_from_stage1(chk_act_.data());
        if (!(d <= config_.restrict_trust)) {
            if (!refs.have_distance_start) {
                refs.distance_start = batch_distance_from_stage1(start_actions(refs));
                refs.have_distance_start = true;
            }
            if (!(d <= refs.distance_start)) return false;
        }
    }
    if (config_.restrict_check == RestrictCheck::None) return true;
    const double tol = config_.restrict_tolerance * config_.v_max();
    const double loss = batch_safety_loss_of_actions();
    if (config_.restrict_check == RestrictCheck::Drift) return drift_passes(refs, loss, tol);
    // A non-finite loss fails every comparison: such a step is never kept.
    if (refs.stage1 && loss <= refs.safety_stage1 + tol) return true;
    return loss <= safety_at_start(refs) + tol;
}

// S moves by (1 - gamma) times the value a change of policy costs (the performance
// difference lemma, with the batch's states standing for the new policy's), so a per-step
// tolerance on S lets the policy slide down by many small steps that each look harmless.
// The fall since stage 1 is scaled back to value and bounded once for the whole stage; a step
// that leaves the batch no less safe than at its start passes too, so a policy that the
// critic's training or another batch put beyond the bound can move back.
bool Agent::drift_passes(StepCheckRefs &refs, double loss, double tol) {
    if (refs.stage1 && (loss - refs.safety_stage1) / (1.0 - config_.gamma) <= tol) return true;
    return loss <= safety_at_start(refs);
}

void Agent::check_actor_step() {
    const size_t n = actor_params_.size();
    float *p = actor_params_.data();
    const float *start = actor_start_.data();
    StepCheckRefs refs;
    // The stage-1 reference alone often admits the step; the values at the step's start are
    // only needed when it does not.
    refs.stage1 = (config_.restrict_check == RestrictCheck::Stage1 ||
                   config_.restrict_check == RestrictCheck::Drift) &&
                  !actor_stage1_.empty();
    refs.trust = config_.restrict_trust > 0 && !actor_stage1_.empty();
    if (refs.trust || refs.stage1) batch_actions(actor_stage1_.data(), chk_ref_act_.data());
    if (refs.stage1) {
        copy_floats(chk_act_.data(), chk_ref_act_.data(), chk_act_.size());
        refs.safety_stage1 = batch_safety_loss_of_actions();
    }
    for (int k = 0;; ++k) {
        if (step_passes(refs)) return;
        if (k == config_.restrict_backtracks) break;
        for (size_t i = 0; i < n; ++i) p[i] = start[i] + 0.5f * (p[i] - start[i]);
        ++check_counters_.backtracks;
    }
    copy_floats(p, start, n);
    ++check_counters_.rejected;
}

}  // namespace cac
