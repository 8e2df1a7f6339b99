// The gradient step: a minibatch, the critic targets and regressions, the actor's gradients
// and its stage-1 or restricted stage-2 step, the temperature.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "core/common/copy.h"
#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/nn/critic_input.h"
#include "core/nn/half.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

void polyak_into(float *target, const float *online, size_t n, float tau) {
    for (size_t i = 0; i < n; ++i) target[i] += tau * (online[i] - target[i]);
}

}  // namespace

// ---- the gradient step -----------------------------------------------------------------
//
// Order (as in SAC): sample; critic targets from the target networks and a fresh next
// action; critic regression (with the targets' Polyak step in the same pass as Adam's);
// actor loss on the updated critics; temperature.
// The twin networks of every active critic are independent tasks for the thread pool.

void Agent::sample_batch() {
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    const int families = (stage_ == 2) ? 2 : 1;
    // The indices first, then the copies, each prefetching the rows of a later sample: the
    // rows lie anywhere in the buffer, and each would otherwise wait for memory in turn.
    for (int j = 0; j < B; ++j) b_index_[j] = size_t(rng_.below(buffer_.size()));
    constexpr int kAhead = 8;
    for (int j = 0; j < B; ++j) {
        if (j + kAhead < B) {
            const size_t later = b_index_[j + kAhead];
            __builtin_prefetch(buffer_.obs(later));
            __builtin_prefetch(buffer_.next_obs(later));
            __builtin_prefetch(buffer_.act(later));
            __builtin_prefetch(buffer_.next_barrier(later));
            __builtin_prefetch(&reward_[0][later]);
        }
        const size_t i = b_index_[j];
        scale_obs(buffer_.obs(i), &b_obs_[size_t(j) * O], 1);
        scale_obs(buffer_.next_obs(i), &b_next_obs_[size_t(j) * O], 1);
        copy_floats(&b_act_[size_t(j) * A], buffer_.act(i), size_t(A));
        for (int f = 0; f < families; ++f) {
            b_notdone_[f][j] = bootstraps(f, i) ? 1.0f : 0.0f;
            b_reward_[f][j] = reward_[f][i];
            b_terminal_[f][j] = terminal_value(f, i);
        }
    }
}

void Agent::run_twins(int families, void (Agent::*fn)(int, int)) {
    auto task = [this, fn](int i) { (this->*fn)(i / 2, i % 2); };
    pool_.run(2 * families, task);
}

void Agent::critic_targets(int family, int twin) {
    TwinCritic &c = critic_[family];
    const int B = config_.batch;
    const bool mean = family == 0 && !config_.tradeoff &&
                      config_.safety_target_action == SafetyTargetAction::Mean;
    fill_critic_input(c.ws[twin].input(), b_next_obs_.data(),
                      mean ? next_act_mean_.data() : next_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.target[twin].data(), c.ws[twin], B);
    std::memcpy(c.q[twin].data(), c.ws[twin].output(), sizeof(float) * B);
}

void TwinCritic::convert_to_half(int twin) {
    half_ok[twin] = fits_half(params[twin].data(), params[twin].size());
    if (half_ok[twin]) floats_to_half(params[twin].data(), params[twin].size(), half[twin].data());
}

const float *TwinCritic::fresh_transposed(int twin) {
    if (!transposed_fresh[twin]) {
        mlp_transpose_weights(layout, params[twin].data(), transposed[twin].data());
        transposed_fresh[twin] = true;
    }
    return transposed[twin].data();
}

void Agent::critic_update(int family, int twin) {
    TwinCritic &c = critic_[family];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), b_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.params[twin].data(), c.ws[twin], B);
    const float *q = c.ws[twin].output();
    float *dq = dq_[family][twin].data();
    double loss = 0;
    for (int j = 0; j < B; ++j) {
        const float d = q[j] - y_[family][j];
        loss += double(d) * d;
        dq[j] = d / float(B);  // d/dq of 0.5 * mean((q - y)^2)
    }
    c.mse[twin] = loss / B;
    mlp_backward(c.layout, c.params[twin].data(), c.ws[twin], B, dq, c.grad[twin].data(), false,
                 false, 0, c.fresh_transposed(twin));
    // The optimizer step belongs to the same task, so it runs in parallel with the twin's,
    // and so does the target's Polyak step: nothing reads the target again in this gradient
    // step, and the critic's parameters do not change after this, so averaging them now
    // gives the same target as at the end of the step.
    c.refused[twin] = !all_finite(c.grad[twin].data(), c.grad[twin].size());
    const float tau = float(config_.tau);
    if (c.refused[twin])
        polyak_into(c.target[twin].data(), c.params[twin].data(), c.params[twin].size(), tau);
    else
        c.adam[twin].step_and_average(c.params[twin].data(), c.grad[twin].data(),
                                      c.target[twin].data(), tau);
    c.transposed_fresh[twin] = c.transposed_fresh[twin] && c.refused[twin];
    if (family == 0 && config_.query_half() && !c.refused[twin]) c.convert_to_half(twin);
}

void Agent::actor_critic_grad(int family, int twin) {
    // Forward pass of the updated critic on (s, pi(s)); the backward half runs after the
    // minimum over the twins is known (see gradient_step).
    TwinCritic &c = critic_[family];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), pi_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, restriction_params(family, twin), c.ws[twin], B);
    std::memcpy(c.q[twin].data(), c.ws[twin].output(), sizeof(float) * B);
}

void Agent::gradient_step() {
    require_trainable("cac_agent_update");
    if (!can_update())
        fail(CAC_ERR_BAD_STATE,
             "agent: the replay buffer holds " + std::to_string(buffer_.size()) +
                 " transitions, fewer than batch=" + std::to_string(config_.batch));
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    const int families = (stage_ == 2) ? 2 : 1;
    const float gamma = float(config_.gamma);
    const float alpha = float(std::exp(double(log_alpha_)));
    sample_batch();

    // Next actions a' ~ pi(.|s') and their log-probabilities.
    std::memcpy(actor_ws_.input(), b_next_obs_.data(), sizeof(float) * O * B);
    mlp_forward(actor_layout_, actor_params_.data(), actor_ws_, B);
    {
        // eps_ and samples_ serve the actor's own sampling again further down.
        const float *out = actor_ws_.output();
        rng_.normal_n(eps_.data(), eps_.size());
        squashed_sample_n(out, A, B, eps_.data(), samples_.data(), next_logp_.data());
        for (size_t i = 0; i < samples_.size(); ++i) next_act_[i] = samples_[i].action;
        for (int j = 0; j < B; ++j)
            for (int k = 0; k < A; ++k)
                next_act_mean_[size_t(j) * A + k] = out[size_t(j) * 2 * A + k];
        tanh_n(next_act_mean_.data(), next_act_mean_.data(), next_act_mean_.size());
    }

    // Targets y = r + gamma (notdone (min_k Q'_k(s', a') [- alpha log pi(a'|s')]) + terminal):
    // notdone per family (bootstraps()), terminal the navigation value of an unsafe ending.
    run_twins(families, &Agent::critic_targets);
    for (int f = 0; f < families; ++f) {
        const bool soft = (f == 1) || config_.tradeoff || config_.backup_entropy;
        const TwinCritic &c = critic_[f];
        for (int j = 0; j < B; ++j) {
            float next_v = std::min(c.q[0][j], c.q[1][j]);
            if (soft) next_v -= alpha * next_logp_[j];
            y_[f][j] = b_reward_[f][j] + gamma * (b_notdone_[f][j] * next_v + b_terminal_[f][j]);
        }
    }

    // Critic regression; a step whose gradient is not finite is refused.
    run_twins(families, &Agent::critic_update);
    for (int f = 0; f < families; ++f) {
        TwinCritic &c = critic_[f];
        c.loss = 0.5 * (c.mse[0] + c.mse[1]);
        counters_.refused_steps += uint64_t(c.refused[0]) + uint64_t(c.refused[1]);
    }

    // Actor: a ~ pi(.|s) by reparameterisation, then g_f = grad J_f for each family.
    rng_.normal_n(eps_.data(), eps_.size());
    actor_gradients(families, alpha);
    const bool actor_held = families == 2 && stage2_steps_ < uint64_t(config_.stage2_critic_warmup);
    if (actor_held) {
        // The navigation critic starts from scratch: let it learn before it steers.
    } else if (families == 2) {
        copy_floats(actor_start_.data(), actor_params_.data(), actor_params_.size());
        RestrictBranch branch;
        if (config_.restrict_space == RestrictSpace::Step) {
            actor_adam2_.direction(g2_.data(), d2_.data());
            branch =
                restrict_direction(config_.restrict, g1_.data(), d2_.data(), e_.data(), e_.size());
            if (all_finite(e_.data(), e_.size())) {
                const float lr = float(config_.stage2_actor_rate(stage2_steps_));
                for (size_t i = 0; i < e_.size(); ++i) actor_params_[i] -= lr * e_[i];
            } else {
                ++counters_.refused_steps;
            }
        } else {
            branch =
                restrict_direction(config_.restrict, g1_.data(), g2_.data(), e_.data(), e_.size());
            if (all_finite(e_.data(), e_.size()))
                actor_adam2_.step(actor_params_.data(), e_.data(),
                                  float(config_.stage2_actor_rate(stage2_steps_)));
            else
                ++counters_.refused_steps;
        }
        if ((config_.restrict_check != RestrictCheck::None || config_.restrict_trust > 0) &&
            config_.restrict.mode != RestrictMode::None)
            check_actor_step();
        switch (branch) {
            case RestrictBranch::Unconstrained:
                ++counters_.restrict_unconstrained;
                break;
            case RestrictBranch::Projected:
                ++counters_.restrict_projected;
                break;
            case RestrictBranch::Fallback:
                ++counters_.restrict_fallback;
                break;
        }
    } else if (all_finite(g1_.data(), g1_.size())) {
        actor_adam_.step(actor_params_.data(), g1_.data());
    } else {
        ++counters_.refused_steps;
    }
    if (families == 2) ++stage2_steps_;

    // Temperature: J(log alpha) = -log alpha * mean(log pi + target_entropy).
    double mean_logp = 0;
    for (int j = 0; j < B; ++j) mean_logp += logp_[j];
    mean_logp /= B;
    const float alpha_grad = float(-(mean_logp + config_.target_entropy));
    if (families == 2 && (config_.stage2_fixed_alpha || actor_held)) {
        // The temperature stays where stage 1 left it. While the critic warm-up holds the
        // actor, the policy's entropy cannot answer the temperature, which would only drift
        // and then hit the actor at once (docs/design.md).
    } else if (std::isfinite(alpha_grad)) {
        alpha_adam_.step(&log_alpha_, &alpha_grad);
    } else {
        ++counters_.refused_steps;
    }

    ++counters_.gradient_steps;
    publish_after_step();
}

void Agent::actor_gradients(int families, float alpha) {
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    // restrict_anchor: J2 += anchor * mean over rows and entries of (pi_det - pi_stage1)^2 on
    // the batch. The stage-1 actions go first: batch_actions runs in actor_ws_.
    const bool anchor = families == 2 && config_.restrict_anchor > 0 && !actor_stage1_.empty();
    if (anchor) batch_actions(actor_stage1_.data(), chk_ref_act_.data());
    const float anchor_scale = float(config_.restrict_anchor / (double(B) * A));
    std::memcpy(actor_ws_.input(), b_obs_.data(), sizeof(float) * O * B);
    mlp_forward(actor_layout_, actor_params_.data(), actor_ws_, B);
    squashed_sample_n(actor_ws_.output(), A, B, eps_.data(), samples_.data(), logp_.data());
    for (size_t i = 0; i < samples_.size(); ++i) pi_act_[i] = samples_[i].action;
    run_twins(families, &Agent::actor_critic_grad);
    // dJ/dQ_min = -1/B on the twin that is the minimum for each sample, 0 on the other.
    for (int f = 0; f < families; ++f) {
        TwinCritic &c = critic_[f];
        double loss = 0;
        for (int j = 0; j < B; ++j) {
            const bool first = c.q[0][j] <= c.q[1][j];
            dq_[f][0][j] = first ? -1.0f / float(B) : 0.0f;
            dq_[f][1][j] = first ? 0.0f : -1.0f / float(B);
            loss += double(alpha) * logp_[j] - (first ? c.q[0][j] : c.q[1][j]);
        }
        actor_loss_[f] = loss / B;
    }
    if (anchor) {
        double sq = 0;
        for (int j = 0; j < B; ++j)
            for (int k = 0; k < A; ++k) {
                const double d = std::tanh(double(actor_ws_.output()[size_t(j) * 2 * A + k])) -
                                 double(chk_ref_act_[size_t(j) * A + k]);
                sq += d * d;
            }
        actor_loss_[1] += double(anchor_scale) * sq;
    }
    run_twins(families, &Agent::critic_action_grad);
    for (int f = 0; f < families; ++f) {
        // With safety_gradient=critic, g1 leaves out the entropy term J1 shares with J2.
        const float alpha_f =
            (f == 0 && families == 2 && config_.safety_gradient == SafetyGradient::Critic) ? 0.0f
                                                                                           : alpha;
        for (int j = 0; j < B; ++j) {
            float *col = &dout_actor_[size_t(j) * 2 * A];
            for (int k = 0; k < A; ++k) {
                const size_t i = size_t(j) * A + k;
                const float dl_da = dl_da_[f][0][i] + dl_da_[f][1][i];
                squashed_backward(samples_[i], eps_[i], alpha_f / float(B), dl_da, &col[k],
                                  &col[A + k]);
                if (anchor && f == 1) {
                    const float t = std::tanh(actor_ws_.output()[size_t(j) * 2 * A + k]);
                    const float d = t - chk_ref_act_[i];
                    col[k] += anchor_scale * 2.0f * d * (1.0f - t * t);
                }
            }
        }
        mlp_backward(actor_layout_, actor_params_.data(), actor_ws_, B, dout_actor_.data(),
                     f == 0 ? g1_.data() : g2_.data(), false, false);
    }
    counters_.actor_loss = actor_loss_[0];
}

void Agent::critic_action_grad(int family, int twin) {
    // dJ/dQ_twin is nonzero only on the samples where this twin is the minimum: the backward
    // pass runs on those columns alone, about half the batch.
    TwinCritic &c = critic_[family];
    const int B = config_.batch, O = obs_dim_, A = act_dim_;
    const float *dq = dq_[family][twin].data();
    int *idx = min_cols_[family][twin].data();
    float *dq_kept = dq_kept_[family][twin].data();
    int n = 0;
    for (int j = 0; j < B; ++j)
        if (dq[j] != 0.0f) {
            idx[n] = j;
            dq_kept[n++] = dq[j];
        }
    float *dl_da = dl_da_[family][twin].data();
    std::fill(dl_da, dl_da + size_t(A) * B, 0.0f);
    if (n == 0) return;
    mlp_keep_columns(c.layout, c.ws[twin], idx, n);
    // Only dQ/da: the input gradient's action rows.
    mlp_backward(c.layout, restriction_params(family, twin), c.ws[twin], n, dq_kept, nullptr, false,
                 true, O, restriction_transposed(family, twin));
    const float *gin = c.ws[twin].input_grad();
    for (int k = 0; k < n; ++k)
        for (int a = 0; a < A; ++a) dl_da[size_t(idx[k]) * A + a] = gin[size_t(k) * A + a];
}

double Agent::actor_objective(const float *obs, const float *eps, int family, Floats *grad) {
    const int B = config_.batch;
    std::memcpy(b_obs_.data(), obs, sizeof(float) * obs_dim_ * B);
    std::memcpy(eps_.data(), eps, sizeof(float) * act_dim_ * B);
    actor_gradients(family + 1, float(alpha()));
    if (grad) *grad = family == 0 ? g1_ : g2_;
    return actor_loss_[family];
}

}  // namespace cac
