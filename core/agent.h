// The CAC agent: a SAC actor, the twin safety critic Q1 (the certificate), the twin
// navigation critic Q2 (stage 2), their targets and optimizers, the entropy temperature, the
// replay buffer and every workspace a gradient step needs, all made at construction.
#ifndef CAC_CORE_AGENT_H
#define CAC_CORE_AGENT_H

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/adam.h"
#include "core/agent_config.h"
#include "core/aligned.h"
#include "core/mlp.h"
#include "core/replay_buffer.h"
#include "core/rng.h"
#include "core/squashed_gaussian.h"
#include "core/thread_pool.h"

namespace cac {

// A twin critic (two Q networks), their targets, gradients and optimizers.
struct TwinCritic {
    MlpLayout layout;
    Floats params[2], target[2], grad[2];
    // params transposed for the backward passes (mlp_transpose_weights), valid while
    // transposed_fresh: every change of params clears it.
    Floats transposed[2];
    bool transposed_fresh[2] = {false, false};
    const float *fresh_transposed(int twin);
    // params as half for the safety queries when query_precision resolves to half (safety
    // critic only), kept current by every change of params while it does. half_ok: every
    // parameter is within the half range; a twin without it is queried in float.
    Halves half[2];
    bool half_ok[2] = {false, false};
    void convert_to_half(int twin);  // half[twin] and half_ok[twin] from params[twin]
    const uint16_t *query_half(int twin, bool wanted) const {
        return wanted && half_ok[twin] ? half[twin].data() : nullptr;
    }
    Adam adam[2];
    MlpWorkspace ws[2];                // training batch
    Floats q[2];                       // per-sample outputs kept between phases
    double mse[2] = {0, 0};            // last regression loss of each twin
    bool refused[2] = {false, false};  // last update refused (non-finite gradient)
    double loss = 0;                   // their mean
};

struct Transition {
    const float *obs, *action, *next_obs, *barrier, *next_barrier;
    size_t n_barriers;
    float lyapunov, next_lyapunov;
    bool terminated;
    bool truncated = false;  // the time limit: terminal only with timelimit_terminal=1
};

struct Safety {
    float value, certificate;
    bool certified;
};

struct AgentCounters {
    uint64_t env_steps = 0, gradient_steps = 0, episodes = 0;
    uint64_t restrict_unconstrained = 0, restrict_projected = 0, restrict_fallback = 0;
    uint64_t refused_steps = 0;
    double actor_loss = 0;
};

class Agent {
  public:
    Agent(int obs_dim, int act_dim, const AgentConfig &config, uint64_t seed);

    int obs_dim() const { return obs_dim_; }
    int act_dim() const { return act_dim_; }
    int stage() const { return stage_; }
    const AgentConfig &config() const { return config_; }
    double alpha() const;
    const AgentCounters &counters() const { return counters_; }
    AgentCounters &counters() { return counters_; }
    const TwinCritic &safety_critic() const { return critic_[0]; }
    const TwinCritic &navigation_critic() const { return critic_[1]; }
    const ReplayBuffer &buffer() const { return buffer_; }
    const MlpLayout &actor_layout() const { return actor_layout_; }
    const Floats &actor_params() const { return actor_params_; }

    // 1 or 2; 2 -> 1 and 2 on a trade-off agent throw BAD_STATE.
    void set_stage(int stage);
    // Changes the keys of changed_agent_config (core/agent_config.h); all or nothing.
    void set_options(const char *overrides);

    // One action for one observation (allocation-free). Stochastic draws use the agent's RNG.
    void act(const float *obs, bool deterministic, float *action);
    // A uniform random action in [-1, 1]^act_dim (warm-up), from the agent's RNG.
    void random_action(float *action);

    // Validates (sizes, finiteness; throws and stores nothing on failure) and stores.
    void observe(const Transition &t);
    bool can_update() const { return buffer_.size() >= size_t(config_.batch); }
    // One gradient step on a uniformly sampled minibatch (allocation-free).
    void gradient_step();

    // Safety of n rows (const, reentrant, allocation-free). actions NULL: V1 under the
    // deterministic policy; else Q1(s, a). obs is n x obs_dim row-major.
    void query_safety(size_t n, const float *obs, const float *actions, Safety *out) const;

    // Serialization of the whole state (see core/checkpoint.h).
    void save(std::vector<uint8_t> &out) const;
    static std::unique_ptr<Agent> load(const uint8_t *data, size_t size);

    // Bitwise equality of every learned and sampled state (weights, optimizer moments,
    // RNG, buffer, counters): what a checkpoint must preserve.
    bool same_state(const Agent &other) const;

    // For tests: J_family = mean(alpha log pi - min Q_family) on a batch (batch x obs_dim
    // row-major) with given reparameterisation noise (batch x act_dim), through the same
    // code as gradient_step; grad (if not NULL) receives its actor gradient.
    double actor_objective(const float *obs, const float *eps, int family, Floats *grad);
    Floats &actor_params_for_test() { return actor_params_; }
    // After changing its parameters, set_options refreshes the half copies.
    TwinCritic &safety_critic_for_test() { return critic_[0]; }
    // The safety gradient g1 of the last gradient step.
    const Floats &last_safety_gradient() const { return g1_; }

  private:
    void sample_batch();
    // Tasks of the thread pool, one per (critic family, twin).
    void critic_targets(int family, int twin);
    void critic_update(int family, int twin);
    void actor_critic_grad(int family, int twin);
    void critic_action_grad(int family, int twin);
    // Policy sample on b_obs_ with noise eps_, the critics' action gradients and the actor
    // gradients g1_ (and g2_ with two families); actor_loss_[f] = J_f.
    void actor_gradients(int families, float alpha);
    float transition_reward(int family, size_t index) const;
    // Fills reward_ for buffer slots [first, last) from the stored values.
    void store_rewards(size_t first, size_t last);
    float terminal_value(int family, size_t index) const;
    bool bootstraps(int family, size_t index) const;
    void run_twins(int families, void (Agent::*fn)(int, int));
    Safety make_safety(float value) const;
    // The safety critic's half weights from its float ones, if query_precision=half.
    void refresh_query_weights();
    // Copies rows observations (row-major) into out, scaled by obs_scale.
    void scale_obs(const float *in, float *out, size_t rows) const;

    int obs_dim_, act_dim_;
    AgentConfig config_;
    int stage_ = 1;
    Rng rng_;
    ThreadPool pool_;

    MlpLayout actor_layout_;
    Floats actor_params_, g1_, g2_, e_;
    Adam actor_adam_;   // stage 1
    Adam actor_adam2_;  // stage 2 (rate lr_actor_stage2): moments of g2 (restrict_space=step)
                        // or of e* (restrict_space=gradient)
    Floats d2_;
    uint64_t stage2_steps_ = 0;  // gradient steps taken in stage 2
    MlpWorkspace actor_ws_;      // training batch
    MlpWorkspace actor_ws_one_;  // act()
    TwinCritic critic_[2];       // 0 safety (or the trade-off critic), 1 navigation
    float log_alpha_ = 0;
    Adam alpha_adam_;
    ReplayBuffer buffer_;
    // Each stored transition's reward for each critic family, computed once when it arrives
    // (alpha0, beta0, lyapunov_power and the reward kind are fixed at creation) and after a
    // checkpoint is read, not for every sample of every batch. Derived: not saved.
    Floats reward_[2];
    AgentCounters counters_;

    // Minibatch (column-major, one column per sample) and per-step scratch.
    Floats b_obs_, b_next_obs_, b_act_, b_reward_[2], b_terminal_[2], b_notdone_[2];
    std::vector<size_t> b_index_;  // the batch's buffer slots
    Floats next_act_, next_act_mean_, next_logp_, y_[2], pi_act_, logp_, eps_;
    std::vector<SquashedSample> samples_;
    Floats dl_da_[2][2];  // per family and twin: dJ/da (act_dim x batch)
    Floats dq_[2][2], dout_actor_;
    // critic_action_grad: the samples where each twin is the minimum, and their dJ/dQ.
    std::vector<int> min_cols_[2][2];
    Floats dq_kept_[2][2];
    double actor_loss_[2] = {0, 0};
};

}  // namespace cac

#endif
