// The agent's construction, options, stage and publication of the query weights, acting,
// and the replay buffer's intake. The rest of its members: the targets each transition gives
// (agent_targets.cpp), the gradient step (agent_update.cpp), the safety queries
// (agent_query.cpp), the stage-2 step check (agent_step_check.cpp), the safety runtime
// (agent_safety.cpp) and files (agent_io.cpp).
#include "core/rl/agent.h"

#include <cmath>
#include <string>
#include <thread>

#include "core/common/copy.h"
#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/common/options.h"
#include "core/rl/memory_budget.h"

namespace cac {
namespace {

std::vector<int> with_ends(int in, const std::vector<int> &hidden, int out) {
    std::vector<int> sizes{in};
    sizes.insert(sizes.end(), hidden.begin(), hidden.end());
    sizes.push_back(out);
    return sizes;
}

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
    board_.resize(actor_params_.size(), critic_[0].params[0].size(), !critic_[0].half[0].empty(),
                  size_t(obs_dim_));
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
    chk_ref_act_.resize(size_t(act_dim) * B);
    chk_start_act_.resize(size_t(act_dim) * B);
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
    AgentConfig next = changed_agent_config(config_, overrides, obs_dim_, act_dim_);
    const bool want = wants_frozen_critic(next, stage_);
    FrozenCritic fresh = frozen_critic_for(want);  // what can throw, before any change
    config_ = std::move(next);
    adopt_frozen_critic(want, fresh);
    refresh_query_weights();
}

bool Agent::wants_frozen_critic(const AgentConfig &c, int stage) const {
    return c.restrict_critic == RestrictCritic::Frozen && stage == 2 && !serving_;
}

FrozenCritic Agent::frozen_critic_for(bool want) const {
    FrozenCritic out;
    if (!want || frozen_q1_.present()) return out;
    for (int k = 0; k < 2; ++k) out.params[k] = critic_[0].params[k];
    transpose_frozen(out);
    return out;
}

void Agent::transpose_frozen(FrozenCritic &f) const {
    const TwinCritic &c = critic_[0];
    for (int k = 0; k < 2; ++k) {
        f.transposed[k].assign(c.transposed[k].size(), 0.0f);
        mlp_transpose_weights(c.layout, f.params[k].data(), f.transposed[k].data());
    }
}

void Agent::adopt_frozen_critic(bool want, FrozenCritic &fresh) noexcept {
    if (!want)
        frozen_q1_ = FrozenCritic();
    else if (fresh.present())
        std::swap(frozen_q1_, fresh);
}

const float *Agent::restriction_params(int family, int twin) const {
    if (family == 0 && frozen_q1_.present()) return frozen_q1_.params[twin].data();
    return critic_[family].params[twin].data();
}

const float *Agent::restriction_transposed(int family, int twin) {
    if (family == 0 && frozen_q1_.present()) return frozen_q1_.transposed[twin].data();
    return critic_[family].fresh_transposed(twin);
}

void Agent::resolve_env_defaults(const EnvDefaults &env) {
    if (!config_.has_auto_keys()) return;
    // The networks' inputs and the stored rewards cannot change under data already learned
    // from.
    const bool fresh = buffer_.size() == 0 && counters_.env_steps == 0;
    std::string text;
    if (config_.obs_scale_auto) {
        std::string list;
        if (fresh && env.obs_scale.size() == size_t(obs_dim_))
            for (double v : env.obs_scale) list += (list.empty() ? "" : ",") + format_double(v);
        text = "obs_scale=" + (list.empty() ? std::string("none") : list);
    }
    if (config_.lyapunov_power_auto)
        text += ";lyapunov_power=" + format_double(fresh ? env.lyapunov_power : 1.0);
    if (config_.unsafe_terminal_lyapunov_auto)
        text += ";unsafe_terminal_lyapunov=" +
                format_double(env.max_safe_lyapunov >= 0 ? env.max_safe_lyapunov : -1.0);
    // A schedule and the gate change no stored data, so they resolve whenever still auto.
    if (config_.lr_actor_stage2_decay_auto)
        text += ";lr_actor_stage2_decay=" + std::to_string(env.lr_actor_stage2_decay);
    if (config_.stage2_gate_auto) text += ";stage2_gate=" + std::to_string(env.stage2_gate);
    // Only the resolved keys are written: queries on other threads read the rest of the
    // config meanwhile (the observation scale they read from the published snapshot, which
    // publish_now() brings up to date).
    AgentConfig next = parse_agent_config(Options::merged(config_.canonical, text.c_str()).c_str(),
                                          obs_dim_, act_dim_);
    config_.obs_scale = std::move(next.obs_scale);
    config_.obs_scale_auto = next.obs_scale_auto;
    config_.lyapunov_power = next.lyapunov_power;
    config_.lyapunov_power_auto = next.lyapunov_power_auto;
    config_.unsafe_terminal_lyapunov = next.unsafe_terminal_lyapunov;
    config_.unsafe_terminal_lyapunov_auto = next.unsafe_terminal_lyapunov_auto;
    config_.lr_actor_stage2_decay = next.lr_actor_stage2_decay;
    config_.lr_actor_stage2_decay_auto = next.lr_actor_stage2_decay_auto;
    config_.stage2_gate = next.stage2_gate;
    config_.stage2_gate_auto = next.stage2_gate_auto;
    config_.canonical = std::move(next.canonical);
    publish_now();
}

void Agent::refresh_query_weights() {
    if (config_.query_half())
        for (int k = 0; k < 2; ++k) critic_[0].convert_to_half(k);
    publish_now();
}

void Agent::publish_now() {
    const TwinCritic &c = critic_[0];
    while (!board_.publish(actor_params_, c.params, c.half, c.half_ok, config_.obs_scale))
        std::this_thread::yield();
    steps_since_publish_ = 0;
}

void Agent::publish_after_step() {
    if (++steps_since_publish_ < config_.publish_every) return;
    const TwinCritic &c = critic_[0];
    if (board_.publish(actor_params_, c.params, c.half, c.half_ok, config_.obs_scale))
        steps_since_publish_ = 0;
}

void Agent::save_actor(ActorSnapshot &out) const {
    out.params = actor_params_;  // same sizes after the first: no allocation
    out.m = actor_adam2_.m();
    out.v = actor_adam2_.v();
    out.adam_steps = actor_adam2_.steps();
    out.log_alpha = log_alpha_;
    out.alpha_m = alpha_adam_.m();
    out.alpha_v = alpha_adam_.v();
    out.alpha_steps = alpha_adam_.steps();
}

void Agent::restore_actor(const ActorSnapshot &in, bool temperature) {
    if (in.params.size() != actor_params_.size() || in.m.size() != actor_adam2_.size() ||
        in.alpha_m.size() != alpha_adam_.size())
        fail(CAC_ERR_INTERNAL, "restore_actor: a snapshot of another agent");
    actor_params_ = in.params;
    actor_adam2_.m() = in.m;
    actor_adam2_.v() = in.v;
    actor_adam2_.set_steps(in.adam_steps);
    if (temperature) {
        log_alpha_ = in.log_alpha;
        alpha_adam_.m() = in.alpha_m;
        alpha_adam_.v() = in.alpha_v;
        alpha_adam_.set_steps(in.alpha_steps);
    }
    publish_now();
}

void Agent::use_stage1_actor() {
    if (!has_stage1_actor())
        fail(CAC_ERR_INTERNAL, "use_stage1_actor: the agent has no stage-1 actor");
    actor_params_ = actor_stage1_;
    publish_now();
}

void Agent::set_actor_between(const Floats &from, const Floats &to, float t) {
    if (from.size() != actor_params_.size() || to.size() != actor_params_.size())
        fail(CAC_ERR_INTERNAL, "set_actor_between: parameters of another agent");
    for (size_t k = 0; k < actor_params_.size(); ++k)
        actor_params_[k] = from[k] + t * (to[k] - from[k]);
    publish_now();
}

void Agent::require_stage_allowed(int stage) const {
    require_trainable("stage");
    if (stage != 1 && stage != 2)
        fail(CAC_ERR_INVALID_ARG, "stage: " + std::to_string(stage) + " is not 1 or 2");
    if (config_.tradeoff && stage == 2)
        fail(CAC_ERR_BAD_STATE, "stage: a trade-off agent (reward=tradeoff:X) has only stage 1");
    if (stage_ == 2 && stage == 1)
        fail(CAC_ERR_BAD_STATE, "stage: the agent is in stage 2 and cannot go back to stage 1");
}

void Agent::set_stage(int stage) {
    require_stage_allowed(stage);
    if (stage_ != 1 || stage != 2) return;
    // The copies first: a failed allocation leaves the agent in stage 1 as it was.
    Floats stage1 = actor_params_;
    const bool want = wants_frozen_critic(config_, 2);
    FrozenCritic fresh = frozen_critic_for(want);
    actor_stage1_.swap(stage1);
    stage_ = 2;
    adopt_frozen_critic(want, fresh);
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

void Agent::scale_rows(const QueryWeights &w, const float *in, float *out, size_t rows) const {
    const size_t O = size_t(obs_dim_);
    for (size_t r = 0; r < rows; ++r)
        for (size_t k = 0; k < O; ++k) out[r * O + k] = in[r * O + k] * w.obs_scale[k];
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
    if (config_.has_auto_keys()) resolve_env_defaults(EnvDefaults{});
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

}  // namespace cac
