// The agent's part of the safety runtime: what `certified` means, the shield, the values
// certification bootstraps from and the regression step that fits the safety critic.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/common/copy.h"
#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/common/rewards.h"
#include "core/nn/critic_input.h"
#include "core/rl/agent.h"

namespace cac {

double Agent::certified_threshold() const {
    return calibration_.present ? calibration_.threshold : 1.0 - config_.epsilon;
}

bool Agent::is_certified(float certificate) const {
    if (calibration_.present) return double(certificate) >= certified_threshold();
    return certificate >= float(certified_threshold());
}

bool Agent::shield_accepts(const Safety &s) const {
    if (!s.certified) return false;
    if (config_.shield_margin <= 0) return true;
    return double(s.certificate) >= certified_threshold() + config_.shield_margin;
}

void Agent::deterministic_action(const float *obs, float *action) const {
    const WeightBoard::Hold hold(board_);
    policy_action(hold.weights(), obs, action);
}

void Agent::policy_action(const QueryWeights &w, const float *obs, float *action) const {
    // Every layer width and obs_dim is within the header's limits (agent_config.cpp).
    const int A = act_dim_;
    float scratch_a[CAC_MAX_HIDDEN_WIDTH], scratch_b[CAC_MAX_HIDDEN_WIDTH];
    float scaled[CAC_MAX_OBS_DIM], out[2 * CAC_MAX_ACT_DIM];
    const float *in = obs;
    if (w.scaled) {
        scale_rows(w, obs, scaled, 1);
        in = scaled;
    }
    mlp_forward_scratch(actor_layout_, w.actor.data(), in, 1, scratch_a, scratch_b, out);
    for (int k = 0; k < A; ++k) action[k] = std::tanh(out[k]);
}

void Agent::shield(const float *obs, const float *nominal, float *action, ShieldResult *r) const {
    // One snapshot for every query of the call, so the answer is that of one policy.
    const WeightBoard::Hold hold(board_);
    const QueryWeights &w = hold.weights();
    const int A = act_dim_;
    float nom[CAC_MAX_ACT_DIM], pi[CAC_MAX_ACT_DIM], trial[CAC_MAX_ACT_DIM];
    for (int k = 0; k < A; ++k) nom[k] = std::clamp(nominal[k], -1.0f, 1.0f);
    Safety s;
    query_with(w, 1, obs, nom, &s);
    r->nominal_certificate = s.certificate;
    // With shield_gate=state the nominal action also needs a certified state: the policy's
    // own certificate, which is what the calibration tested.
    const bool keep = shield_accepts(s), gated = config_.shield_gate == ShieldGate::State;
    Safety best{};
    if (!keep || gated) {
        policy_action(w, obs, pi);
        query_with(w, 1, obs, pi, &best);
    }
    if (keep && (!gated || best.certified)) {
        copy_floats(action, nom, size_t(A));
        r->intervened = false;
        r->applied_certificate = s.certificate;
        return;
    }
    // The policy's action is the one the certificate speaks for: if even it is not
    // certified, nothing on the segment is known to be better.
    double lo = 0.0;  // the largest step toward the nominal action known to be certified
    if (best.certified) {
        double hi = 1.0;
        for (int i = 0; i < CAC_SHIELD_BISECTIONS; ++i) {
            const double mid = 0.5 * (lo + hi);
            for (int k = 0; k < A; ++k) trial[k] = float(pi[k] + mid * (double(nom[k]) - pi[k]));
            Safety t;
            query_with(w, 1, obs, trial, &t);
            if (shield_accepts(t)) {
                lo = mid;
                best = t;
            } else {
                hi = mid;
            }
        }
    }
    for (int k = 0; k < A; ++k) action[k] = float(pi[k] + lo * (double(nom[k]) - pi[k]));
    r->intervened = std::memcmp(action, nom, sizeof(float) * size_t(A)) != 0;
    r->applied_certificate = best.certificate;
}

float Agent::safety_reward_of(const float *h, const float *h_next, size_t n_barriers) const {
    return safety_reward(h, h_next, n_barriers, float(config_.alpha0));
}

double Agent::fit_safety_critic(const float *obs, const float *act, const float *y, Adam adam[2],
                                float lr) {
    require_trainable("cac_certify");
    const int B = config_.batch;
    scale_obs(obs, b_obs_.data(), size_t(B));
    copy_floats(b_act_.data(), act, size_t(act_dim_) * size_t(B));
    fit_y_ = y;
    fit_adam_ = adam;
    fit_lr_ = lr;
    run_twins(1, &Agent::fit_twin);
    fit_y_ = nullptr;
    fit_adam_ = nullptr;
    const TwinCritic &c = critic_[0];
    counters_.refused_steps += uint64_t(c.refused[0]) + uint64_t(c.refused[1]);
    publish_after_step();
    return 0.5 * (c.mse[0] + c.mse[1]);
}

void Agent::fit_twin(int, int twin) {
    TwinCritic &c = critic_[0];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), b_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.params[twin].data(), c.ws[twin], B);
    const float *q = c.ws[twin].output();
    float *dq = dq_[0][twin].data();
    double loss = 0;
    for (int j = 0; j < B; ++j) {
        const float d = q[j] - fit_y_[j];
        loss += double(d) * d;
        dq[j] = d / float(B);
    }
    c.mse[twin] = loss / B;
    mlp_backward(c.layout, c.params[twin].data(), c.ws[twin], B, dq, c.grad[twin].data(), false,
                 false, 0, c.fresh_transposed(twin));
    c.refused[twin] = !all_finite(c.grad[twin].data(), c.grad[twin].size());
    if (c.refused[twin]) return;
    fit_adam_[twin].step(c.params[twin].data(), c.grad[twin].data(), fit_lr_);
    c.transposed_fresh[twin] = false;
    if (config_.query_half()) c.convert_to_half(twin);
}

void Agent::finish_safety_fit() {
    TwinCritic &c = critic_[0];
    for (int k = 0; k < 2; ++k) {
        c.target[k] = c.params[k];
        c.transposed_fresh[k] = false;
    }
    refresh_query_weights();
}

}  // namespace cac
