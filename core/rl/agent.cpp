#include "core/rl/agent.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>

#include "core/common/copy.h"
#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/common/options.h"
#include "core/common/rewards.h"
#include "core/nn/critic_input.h"
#include "core/nn/half.h"
#include "core/rl/memory_budget.h"

namespace cac {
namespace {

std::vector<int> with_ends(int in, const std::vector<int> &hidden, int out) {
    std::vector<int> sizes{in};
    sizes.insert(sizes.end(), hidden.begin(), hidden.end());
    sizes.push_back(out);
    return sizes;
}

void polyak_into(float *target, const float *online, size_t n, float tau) {
    for (size_t i = 0; i < n; ++i) target[i] += tau * (online[i] - target[i]);
}

// Stack scratch of the const safety queries; see query_safety.
constexpr int kQueryScratch = 4096;  // floats; at least every layer width (<= 4096)
constexpr int kQueryChunk = 256;     // rows per pass

}  // namespace

namespace {

// Runs before any member allocates (it is the first initializer's argument).
int checked_obs_dim(int obs_dim, int act_dim, const AgentConfig &config, bool serving) {
    require_memory_for_agent(obs_dim, act_dim, config, serving);
    return obs_dim;
}

}  // namespace

Agent::Agent(int obs_dim, int act_dim, const AgentConfig &config, uint64_t seed, bool serving)
    : obs_dim_(checked_obs_dim(obs_dim, act_dim, config, serving)),
      act_dim_(act_dim),
      config_(config),
      serving_(serving),
      rng_(seed),
      pool_(serving ? 1 : config.threads),
      log_alpha_(float(std::log(config.alpha_init))) {
    const int B = config_.batch;
    actor_layout_ = MlpLayout(with_ends(obs_dim, config_.actor_hidden, 2 * act_dim));
    actor_params_.resize(actor_layout_.num_params());
    actor_layout_.init(actor_params_.data(), rng_);
    actor_ws_one_ = MlpWorkspace(actor_layout_, 1);
    // A serving agent acts and queries: the actor and the safety critic's twins, nothing that
    // only training reads (it would be most of the memory: the replay buffer, the moments).
    const int families = serving ? 1 : (config_.tradeoff ? 1 : 2);
    for (int f = 0; f < families; ++f) {
        TwinCritic &c = critic_[f];
        c.layout = MlpLayout(with_ends(obs_dim + act_dim, config_.critic_hidden, 1));
        for (int k = 0; k < 2; ++k) {
            c.params[k].resize(c.layout.num_params());
            c.layout.init(c.params[k].data(), rng_);
            if (f == 0) c.half[k].resize(c.params[k].size());
        }
    }
    board_.resize(actor_params_.size(), critic_[0].params[0].size(), !critic_[0].half[0].empty());
    if (serving) {
        refresh_query_weights();
        return;
    }
    g1_.resize(actor_params_.size());
    g2_.resize(actor_params_.size());
    e_.resize(actor_params_.size());
    actor_adam_ = Adam(actor_params_.size(), AdamConfig{config_.lr_actor});
    actor_adam2_ = Adam(actor_params_.size(), AdamConfig{config_.lr_actor_stage2});
    d2_.resize(actor_params_.size());
    actor_start_.resize(actor_params_.size());
    chk_act_.resize(size_t(act_dim) * B);
    for (auto &q : chk_q_) q.resize(B);
    actor_ws_ = MlpWorkspace(actor_layout_, B);
    alpha_adam_ = Adam(1, AdamConfig{config_.lr_alpha});
    for (int f = 0; f < families; ++f) {
        TwinCritic &c = critic_[f];
        for (int k = 0; k < 2; ++k) {
            c.target[k] = c.params[k];
            c.grad[k].resize(c.params[k].size());
            c.transposed[k].resize(c.params[k].size());
            c.adam[k] = Adam(c.params[k].size(), AdamConfig{config_.lr_critic});
            c.ws[k] = MlpWorkspace(c.layout, B);
            c.q[k].resize(B);
            dl_da_[f][k].resize(size_t(act_dim) * B);
            dq_[f][k].resize(B);
            dq_kept_[f][k].resize(B);
            min_cols_[f][k].resize(B);
        }
        y_[f].resize(B);
        b_reward_[f].resize(B);
        b_terminal_[f].resize(B);
        b_notdone_[f].resize(B);
    }
    buffer_ = ReplayBuffer(size_t(config_.buffer), obs_dim, act_dim);

    b_obs_.resize(size_t(obs_dim) * B);
    b_next_obs_.resize(size_t(obs_dim) * B);
    b_act_.resize(size_t(act_dim) * B);
    b_index_.resize(B);
    next_act_.resize(size_t(act_dim) * B);
    next_act_mean_.resize(size_t(act_dim) * B);
    next_logp_.resize(B);
    pi_act_.resize(size_t(act_dim) * B);
    logp_.resize(B);
    eps_.resize(size_t(act_dim) * B);
    samples_.resize(size_t(act_dim) * B);
    dout_actor_.resize(size_t(2 * act_dim) * B);
    refresh_query_weights();
}

void Agent::require_trainable(const char *call) const {
    if (serving_)
        fail(CAC_ERR_BAD_STATE,
             std::string(call) +
                 ": the agent was loaded from an exported certificate file, "
                 "which serves queries only (load the full checkpoint to train)");
}

double Agent::alpha() const {
    return std::exp(double(log_alpha_));
}

void Agent::set_options(const char *overrides) {
    config_ = changed_agent_config(config_, overrides, obs_dim_, act_dim_);
    refresh_query_weights();
}

void Agent::resolve_env_defaults(const std::vector<double> &scale, double max_lyapunov) {
    if (!config_.obs_scale_auto && !config_.unsafe_terminal_lyapunov_auto) return;
    std::string text;
    if (config_.obs_scale_auto) {
        // The networks' inputs cannot change scale under data already learned from.
        const bool fresh = buffer_.size() == 0 && counters_.env_steps == 0;
        std::string list;
        if (fresh && scale.size() == size_t(obs_dim_))
            for (double v : scale) list += (list.empty() ? "" : ",") + format_double(v);
        text = "obs_scale=" + (list.empty() ? std::string("none") : list);
    }
    if (config_.unsafe_terminal_lyapunov_auto)
        text +=
            ";unsafe_terminal_lyapunov=" + format_double(max_lyapunov >= 0 ? max_lyapunov : -1.0);
    config_ = parse_agent_config(Options::merged(config_.canonical, text.c_str()).c_str(), obs_dim_,
                                 act_dim_);
}

void Agent::refresh_query_weights() {
    if (config_.query_half)
        for (int k = 0; k < 2; ++k) critic_[0].convert_to_half(k);
    publish_now();
}

void Agent::publish_now() {
    const TwinCritic &c = critic_[0];
    while (!board_.publish(actor_params_, c.params, c.half, c.half_ok)) std::this_thread::yield();
    steps_since_publish_ = 0;
}

void Agent::publish_after_step() {
    if (++steps_since_publish_ < config_.publish_every) return;
    const TwinCritic &c = critic_[0];
    if (board_.publish(actor_params_, c.params, c.half, c.half_ok)) steps_since_publish_ = 0;
}

void Agent::set_stage(int stage) {
    require_trainable("stage");
    if (stage != 1 && stage != 2)
        fail(CAC_ERR_INVALID_ARG, "stage: " + std::to_string(stage) + " is not 1 or 2");
    if (config_.tradeoff && stage == 2)
        fail(CAC_ERR_BAD_STATE, "stage: a trade-off agent (reward=tradeoff:X) has only stage 1");
    if (stage_ == 2 && stage == 1)
        fail(CAC_ERR_BAD_STATE, "stage: the agent is in stage 2 and cannot go back to stage 1");
    if (stage_ == 1 && stage == 2) actor_stage1_ = actor_params_;
    stage_ = stage;
}

// ---- acting ----------------------------------------------------------------------------

void Agent::act(const float *obs, bool deterministic, float *action) {
    scale_obs(obs, actor_ws_one_.input(), 1);
    mlp_forward(actor_layout_, actor_params_.data(), actor_ws_one_, 1);
    const float *out = actor_ws_one_.output();
    for (int j = 0; j < act_dim_; ++j) {
        if (deterministic)
            action[j] = std::tanh(out[j]);
        else
            action[j] = squashed_sample(out[j], out[act_dim_ + j], float(rng_.normal())).action;
    }
}

void Agent::random_action(float *action) {
    for (int j = 0; j < act_dim_; ++j) action[j] = float(rng_.uniform(-1.0, 1.0));
}

void Agent::scale_obs(const float *in, float *out, size_t rows) const {
    const size_t O = size_t(obs_dim_);
    if (config_.obs_scale.empty()) {
        copy_floats(out, in, O * rows);
        return;
    }
    for (size_t r = 0; r < rows; ++r)
        for (size_t k = 0; k < O; ++k) out[r * O + k] = in[r * O + k] * float(config_.obs_scale[k]);
}

// ---- replay ----------------------------------------------------------------------------

void Agent::observe(const Transition &t) {
    require_trainable("cac_agent_observe");
    if (!t.obs) fail(CAC_ERR_NULL_ARG, "transition->obs is NULL");
    if (!t.action) fail(CAC_ERR_NULL_ARG, "transition->action is NULL");
    if (!t.next_obs) fail(CAC_ERR_NULL_ARG, "transition->next_obs is NULL");
    if (t.n_barriers == 0 || t.n_barriers > 1024)
        fail(CAC_ERR_INVALID_ARG,
             "transition->n_barriers: " + std::to_string(t.n_barriers) + " is not in [1, 1024]");
    if (!t.barrier) fail(CAC_ERR_NULL_ARG, "transition->barrier is NULL");
    if (!t.next_barrier) fail(CAC_ERR_NULL_ARG, "transition->next_barrier is NULL");
    if (buffer_.n_barriers() != 0 && size_t(buffer_.n_barriers()) != t.n_barriers)
        fail(CAC_ERR_SIZE_MISMATCH,
             "transition->n_barriers: " + std::to_string(t.n_barriers) + " differs from the " +
                 std::to_string(buffer_.n_barriers()) + " fixed by the first transition");
    const size_t nb = t.n_barriers;
    require_finite(t.obs, obs_dim_, "transition->obs");
    require_finite(t.action, act_dim_, "transition->action");
    require_finite(t.next_obs, obs_dim_, "transition->next_obs");
    require_finite(t.barrier, nb, "transition->barrier");
    require_finite(t.next_barrier, nb, "transition->next_barrier");
    require_finite(&t.lyapunov, 1, "transition->lyapunov");
    require_finite(&t.next_lyapunov, 1, "transition->next_lyapunov");
    // Data that does not come from cac_train brings no environment to take defaults from.
    if (config_.obs_scale_auto || config_.unsafe_terminal_lyapunov_auto)
        resolve_env_defaults({}, -1.0);
    buffer_.set_barriers(int(nb));
    const ReplayBuffer::Ending ending =
        t.terminated ? ReplayBuffer::kTerminated
                     : ((t.truncated && config_.timelimit_terminal) ? ReplayBuffer::kTimeLimit
                                                                    : ReplayBuffer::kContinues);
    const size_t slot = buffer_.next_slot();
    buffer_.add(t.obs, t.action, t.next_obs, t.barrier, t.next_barrier, t.lyapunov, t.next_lyapunov,
                ending);
    store_rewards(slot, slot + 1);
}

void Agent::store_rewards(size_t first, size_t last) {
    const int families = config_.tradeoff ? 1 : 2;
    // The rewards grow with the buffer's storage, not to its capacity at once.
    for (int f = 0; f < families; ++f)
        if (reward_[f].size() < buffer_.rows()) reward_[f].resize(buffer_.rows());
    for (size_t i = first; i < last; ++i)
        for (int f = 0; f < families; ++f) reward_[f][i] = transition_reward(f, i);
}

float Agent::transition_reward(int family, size_t i) const {
    // Only the reward the family needs: store_rewards asks once per family and transition.
    const auto r2 = [&] {
        return navigation_reward(float(config_.navigation_lyapunov(buffer_.lyapunov(i))),
                                 float(config_.navigation_lyapunov(buffer_.next_lyapunov(i))),
                                 float(config_.beta0));
    };
    if (family == 1) return r2();
    const float r1 = safety_reward(buffer_.barrier(i), buffer_.next_barrier(i),
                                   size_t(buffer_.n_barriers()), float(config_.alpha0));
    if (config_.tradeoff)
        return float(config_.tradeoff_x) * r1 + float(1.0 - config_.tradeoff_x) * r2();
    return r1;
}

// Whether critic family's target continues past transition i: always but at a termination;
// for the safety critic also at a termination in a safe state (safe_termination_bootstraps).
bool Agent::bootstraps(int family, size_t i) const {
    if (!buffer_.terminated(i)) return true;
    if (family != 0 || config_.tradeoff || !config_.safe_termination_bootstraps) return false;
    if (buffer_.ending(i) == ReplayBuffer::kTimeLimit) return false;  // terminal by choice
    return buffer_.next_safe(i);
}

float Agent::terminal_value(int family, size_t i) const {
    if (!config_.unsafe_terminal_value || !buffer_.terminated(i) || buffer_.next_safe(i))
        return 0.0f;
    // The Lyapunov function stays at l(s') forever: r2 = -beta0 l(s') at every later step.
    const double l = config_.unsafe_terminal_lyapunov >= 0 ? config_.unsafe_terminal_lyapunov
                                                           : double(buffer_.next_lyapunov(i));
    const double stay = -config_.beta0 * config_.navigation_lyapunov(l) / (1.0 - config_.gamma);
    if (family == 1) return float(stay);
    return config_.tradeoff ? float((1.0 - config_.tradeoff_x) * stay) : 0.0f;
}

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
    const bool mean = family == 0 && !config_.tradeoff && config_.safety_target_mean;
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
    if (family == 0 && config_.query_half && !c.refused[twin]) c.convert_to_half(twin);
}

void Agent::actor_critic_grad(int family, int twin) {
    // Forward pass of the updated critic on (s, pi(s)); the backward half runs after the
    // minimum over the twins is known (see gradient_step).
    TwinCritic &c = critic_[family];
    const int B = config_.batch;
    fill_critic_input(c.ws[twin].input(), b_obs_.data(), pi_act_.data(), obs_dim_, act_dim_, B);
    mlp_forward(c.layout, c.params[twin].data(), c.ws[twin], B);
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
        if (config_.restrict_step) {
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
        if (config_.restrict_check != RestrictCheck::None &&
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
    run_twins(families, &Agent::critic_action_grad);
    for (int f = 0; f < families; ++f) {
        // With safety_gradient=critic, g1 leaves out the entropy term J1 shares with J2.
        const float alpha_f = (f == 0 && families == 2 && config_.g1_critic_only) ? 0.0f : alpha;
        for (int j = 0; j < B; ++j) {
            float *col = &dout_actor_[size_t(j) * 2 * A];
            for (int k = 0; k < A; ++k) {
                const size_t i = size_t(j) * A + k;
                const float dl_da = dl_da_[f][0][i] + dl_da_[f][1][i];
                squashed_backward(samples_[i], eps_[i], alpha_f / float(B), dl_da, &col[k],
                                  &col[A + k]);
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
    mlp_backward(c.layout, c.params[twin].data(), c.ws[twin], n, dq_kept, nullptr, false, true, O,
                 c.fresh_transposed(twin));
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

// ---- safety queries --------------------------------------------------------------------

Safety Agent::make_safety(float value) const {
    Safety s;
    s.value = value;
    const double c = double(value) / config_.v_max();
    s.certificate = float(c < 0.0 ? 0.0 : (c > 1.0 ? 1.0 : c));
    s.certified = is_certified(s.certificate);
    return s;
}

void Agent::query_safety(size_t n, const float *obs, const float *actions, Safety *out) const {
    // One snapshot answers the whole call.
    const WeightBoard::Hold hold(board_);
    query_with(hold.weights(), n, obs, actions, out);
}

void Agent::query_with(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                       Safety *out) const {
    // kQueryChunk rows at a time, so the twins' outputs fit on this call's stack.
    float q0[kQueryChunk], q1[kQueryChunk];
    for (size_t start = 0; start < n; start += kQueryChunk) {
        const size_t m = std::min(size_t(kQueryChunk), n - start);
        safety_twins(w, m, obs + start * obs_dim_, actions ? actions + start * act_dim_ : nullptr,
                     q0, q1);
        for (size_t j = 0; j < m; ++j) out[start + j] = make_safety(std::min(q0[j], q1[j]));
    }
}

void Agent::policy_values(size_t n, const float *obs, float *out) const {
    const WeightBoard::Hold hold(board_);
    float q0[kQueryChunk], q1[kQueryChunk];
    for (size_t start = 0; start < n; start += kQueryChunk) {
        const size_t m = std::min(size_t(kQueryChunk), n - start);
        safety_twins(hold.weights(), m, obs + start * obs_dim_, nullptr, q0, q1);
        for (size_t j = 0; j < m; ++j) out[start + j] = 0.5f * (q0[j] + q1[j]);
    }
}

void Agent::safety_twins(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                         float *q0, float *q1) const {
    // Everything lives on this call's stack (about 70 KB), so any number of threads may query
    // at once and nothing is allocated. Rows go through in chunks that fit the scratch.
    const TwinCritic &c = critic_[0];
    const int O = obs_dim_, A = act_dim_;
    const int width = std::max({c.layout.max_width(), actor_layout_.max_width(), O + A});
    const int chunk = std::min(kQueryChunk, std::max(1, kQueryScratch / width));
    float scratch_a[kQueryScratch], scratch_b[kQueryScratch], input[kQueryScratch];
    float scaled[kQueryScratch];
    for (size_t start = 0; start < n; start += size_t(chunk)) {
        const int m = int(std::min(size_t(chunk), n - start));
        // Row-major n x O is column-major O x n: the rows are the network input as they are.
        const float *obs_rows = obs + start * O;
        if (!config_.obs_scale.empty()) {
            scale_obs(obs_rows, scaled, size_t(m));
            obs_rows = scaled;
        }
        const float *act_rows;
        float *act_buf = scratch_a;  // free between the actor and the critics
        if (actions) {
            act_rows = actions + start * A;
        } else {
            mlp_forward_scratch(actor_layout_, w.actor.data(), obs_rows, m, scratch_a, scratch_b,
                                input);
            for (int j = 0; j < m; ++j)
                for (int k = 0; k < A; ++k) act_buf[j * A + k] = std::tanh(input[j * 2 * A + k]);
            act_rows = act_buf;
        }
        fill_critic_input(input, obs_rows, act_rows, O, A, m);
        // The twins' weights (four 256 x 256 matrices at the AUV shapes, just over 1 MB) do
        // not quite fit in L2, and read in the same order every time each pass would evict
        // what the next one reads first. Alternating which twin goes first makes a query start
        // on what the previous one read last. The order changes no bit of the result.
        static thread_local unsigned calls = 0;
        const int first = int(calls++ & 1u);
        float *q[2] = {q0 + start, q1 + start};
        for (int k : {first, 1 - first})
            mlp_forward_scratch(c.layout, w.critic[k].data(), input, m, scratch_a, scratch_b, q[k],
                                w.query_half(k, config_.query_half));
    }
}

}  // namespace cac
