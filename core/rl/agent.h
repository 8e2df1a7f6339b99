// The CAC agent: a SAC actor, the twin safety critic Q1 (the certificate), the twin
// navigation critic Q2 (stage 2), their targets and optimizers, the entropy temperature, the
// replay buffer and every workspace a gradient step needs, all made at construction.
#ifndef CAC_CORE_AGENT_H
#define CAC_CORE_AGENT_H

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/common/aligned.h"
#include "core/common/rng.h"
#include "core/common/serialize.h"
#include "core/common/thread_pool.h"
#include "core/nn/adam.h"
#include "core/nn/mlp.h"
#include "core/nn/squashed_gaussian.h"
#include "core/rl/agent_config.h"
#include "core/rl/replay_buffer.h"
#include "core/rl/weight_board.h"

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

// A copy of the safety twins that does not train (restrict_critic=frozen), with the
// transposes the backward passes read. All four arrays are set together or none is.
struct FrozenCritic {
    Floats params[2], transposed[2];
    bool present() const { return !params[0].empty(); }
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

// What cac_calibrate measured and chose (include/cac/cac.h, cac_calibration); saved with
// the agent. Until `present`, certified means certificate >= 1 - epsilon.
struct Calibration {
    bool present = false;
    uint32_t states = 0, horizon = 0, unsafe = 0, certified = 0, certified_unsafe = 0;
    double confidence = 0, threshold = 0, risk_bound = 0, auroc = 0, epsilon = 0;
};

struct ShieldResult {
    bool intervened = false;
    float nominal_certificate = 0, applied_certificate = 0;
};

struct AgentCounters {
    uint64_t env_steps = 0, gradient_steps = 0, episodes = 0;
    uint64_t restrict_unconstrained = 0, restrict_projected = 0, restrict_fallback = 0;
    uint64_t refused_steps = 0;
    double actor_loss = 0;
};

// The references one stage-2 step check compares with, on the step's batch: the safety of
// the stage-1 policy and of the step's start, and the start's distance from stage 1.
struct StepCheckRefs {
    bool stage1 = false, trust = false;
    double safety_stage1 = 0.0;
    bool have_safety_start = false;
    double safety_start = 0.0;
    bool have_distance_start = false;
    double distance_start = 0.0;
    bool have_start_actions = false;  // chk_start_act_ holds pi_det at the step's start
};

// What the stage-2 step check did (restrict_check): halvings of steps and steps refused
// outright because no halving passed.
struct StepCheckCounters {
    uint64_t backtracks = 0, rejected = 0;
};

// What cac_train's stage-2 gate did (core/loop/stage2_gate.h): tests of the actor, and tests
// after which it was put back to the last accepted one.
struct GateCounters {
    uint64_t tests = 0, rejections = 0;
};

// The actor and its stage-2 optimizer, for the gate to put back, with the entropy
// temperature and its optimizer (stage2_gate_temperature=restore: the temperature answers the
// actor's entropy, and updates made while a rejected actor trained push the accepted one).
struct ActorSnapshot {
    Floats params, m, v;
    uint64_t adam_steps = 0;
    float log_alpha = 0;
    Floats alpha_m, alpha_v;
    uint64_t alpha_steps = 0;
};

// What an environment knows of its own scales (sim/env.h), for the keys left at auto.
struct EnvDefaults {
    std::vector<double> obs_scale;    // empty: none known
    double max_safe_lyapunov = -1.0;  // negative: not known
    double lyapunov_power = 1.0;
    int64_t lr_actor_stage2_decay = 0;  // 0: a constant stage-2 rate
    int64_t stage2_gate = 0;            // 0: no stage-2 gate
};

class Agent {
  public:
    // serving: only the actor and the safety critic, for an agent read from an exported
    // certificate file; the training calls then throw BAD_STATE.
    Agent(int obs_dim, int act_dim, const AgentConfig &config, uint64_t seed, bool serving = false);

    int obs_dim() const { return obs_dim_; }
    int act_dim() const { return act_dim_; }
    int stage() const { return stage_; }
    const AgentConfig &config() const { return config_; }
    double alpha() const;
    const AgentCounters &counters() const { return counters_; }
    const StepCheckCounters &check_counters() const { return check_counters_; }
    GateCounters &gate_counters() { return gate_counters_; }
    const GateCounters &gate_counters() const { return gate_counters_; }
    // Copies the actor, its stage-2 optimizer and the temperature into `out` (sized on first
    // use only).
    void save_actor(ActorSnapshot &out) const;
    // Puts the actor and its optimizer back from a save_actor of this agent, and the
    // temperature too if `temperature`, and publishes them.
    void restore_actor(const ActorSnapshot &in, bool temperature = false);
    // Whether the agent holds the actor stage 2 began with (every agent that has been in
    // stage 2), and whether the current actor is that one.
    bool has_stage1_actor() const { return actor_stage1_.size() == actor_params_.size(); }
    bool actor_is_stage1() const { return actor_stage1_ == actor_params_; }
    // Sets the actor to the stage-1 one, keeping the optimizer and temperature, and publishes.
    void use_stage1_actor();
    // Sets the actor to from + t (to - from), keeping the optimizer and temperature, and
    // publishes (from and to of this agent's actor size).
    void set_actor_between(const Floats &from, const Floats &to, float t);
    AgentCounters &counters() { return counters_; }
    const TwinCritic &safety_critic() const { return critic_[0]; }
    const TwinCritic &navigation_critic() const { return critic_[1]; }
    const ReplayBuffer &buffer() const { return buffer_; }
    const MlpLayout &actor_layout() const { return actor_layout_; }
    const Floats &actor_params() const { return actor_params_; }

    // 1 or 2; 2 -> 1 and 2 on a trade-off agent throw BAD_STATE.
    void set_stage(int stage);
    // Throws what set_stage(stage) would, changing nothing.
    void require_stage_allowed(int stage) const;
    // Changes the keys of changed_agent_config (core/rl/agent_config.h); all or nothing.
    void set_options(const char *overrides);
    // Resolves the keys left at auto from what an environment knows of itself (sim/env.h):
    // obs_scale and lyapunov_power take the environment's if the agent has learned from
    // nothing yet (else none and 1, what its data was learned with), unsafe_terminal_lyapunov
    // takes max_safe_lyapunov (-1 when negative: l(s') itself).
    void resolve_env_defaults(const EnvDefaults &env);

    // One action for one observation (allocation-free). Stochastic draws use the agent's RNG.
    void act(const float *obs, bool deterministic, float *action);
    // A uniform random action in [-1, 1]^act_dim (warm-up), from the agent's RNG.
    void random_action(float *action);
    // Draws of the agent's RNG for the loops that drive it (certification, calibration).
    double uniform01() { return rng_.uniform(); }
    uint64_t below(uint64_t n) { return rng_.below(n); }

    // Validates (sizes, finiteness; throws and stores nothing on failure) and stores.
    void observe(const Transition &t);
    bool can_update() const { return buffer_.size() >= size_t(config_.batch); }
    // One gradient step on a uniformly sampled minibatch (allocation-free).
    void gradient_step();

    // Safety of n rows (const, reentrant, allocation-free). actions NULL: V1 under the
    // deterministic policy; else Q1(s, a). obs is n x obs_dim row-major.
    void query_safety(size_t n, const float *obs, const float *actions, Safety *out) const;

    // Serialization of the whole state (core/rl/agent_io.cpp).
    void save(std::vector<uint8_t> &out) const;
    // version: the file's format version (core/common/serialize.h), for what older files lack.
    static std::unique_ptr<Agent> load(const uint8_t *data, size_t size,
                                       uint32_t version = kFormatVersion);
    // The certificate file: actor, safety critic, calibration, RNG (core/rl/agent_io.cpp).
    void export_to(std::vector<uint8_t> &out) const;
    static std::unique_ptr<Agent> load_export(const uint8_t *data, size_t size,
                                              uint32_t version = kFormatVersion);
    // Either kind of cac file, by the kind in its header.
    static std::unique_ptr<Agent> load_file(const std::vector<uint8_t> &file);

    // Makes the current actor and safety critic what the queries read (core/rl/weight_board.h);
    // waits for a free slot (readers hold one for a single query).
    void publish_now();

    bool serving() const { return serving_; }
    // The spec of the environment of the last training call (sim::Episode::spec), "" if none;
    // saved with the agent and its certificate, so a host can tell an agent of other dynamics.
    const std::string &trained_env() const { return trained_env_; }
    void set_trained_env(const std::string &spec) { trained_env_ = spec; }
    // Throws BAD_STATE naming `call` on a serving agent.
    void require_trainable(const char *call) const;

    // ---- the safety runtime (core/rl/agent_safety.cpp) ----
    const Calibration &calibration() const { return calibration_; }
    void set_calibration(const Calibration &c) { calibration_ = c; }
    // The calibrated threshold, else 1 - epsilon.
    double certified_threshold() const;
    // Whether a certificate counts as certified: at least certified_threshold().
    bool is_certified(float certificate) const;
    // Whether cac_shield may apply an action other than the policy's with this certificate:
    // certified, and at least shield_margin above the threshold.
    bool shield_accepts(const Safety &s) const;
    // pi_det(obs) on this call's stack (const, reentrant, allocation-free).
    void deterministic_action(const float *obs, float *action) const;
    // The action to apply instead of a host's nominal one (cac_shield; const, reentrant).
    void shield(const float *obs, const float *nominal, float *action, ShieldResult *out) const;
    // Mean over the twin safety critics of Q1(s, pi_det(s)) for n rows of obs: the value
    // of the policy that certification bootstraps from (no minimum: it evaluates).
    void policy_values(size_t n, const float *obs, float *out) const;
    // One Adam step (rate lr) of each safety twin on 0.5 mean (Q_k(s, a) - y)^2 over `batch`
    // rows (obs batch x obs_dim, act batch x act_dim, row-major); returns the mean loss.
    double fit_safety_critic(const float *obs, const float *act, const float *y, Adam adam[2],
                             float lr);
    // After fitting: targets equal the fitted twins, derived copies refreshed.
    void finish_safety_fit();
    // r1 of a transition from barrier values, with the agent's alpha0.
    float safety_reward_of(const float *h, const float *h_next, size_t n_barriers) const;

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
    // The last gradient step's batch: scaled observations, batch x obs_dim row-major.
    const Floats &last_batch_obs() const { return b_obs_; }
    // The actor stage 2 started from (empty before stage 2).
    const Floats &stage1_actor() const { return actor_stage1_; }

  private:
    // The start both kinds of file share (core/rl/agent_io.cpp): dimensions and options, then
    // stage, RNG state and actor, which read_policy reads into a constructed agent.
    void write_head(ByteWriter &w) const;
    void read_policy(ByteReader &r);
    // restrict_critic=frozen: the frozen safety twins save() wrote after everything else.
    void read_frozen_critic(ByteReader &r);
    void sample_batch();
    // Tasks of the thread pool, one per (critic family, twin).
    void critic_targets(int family, int twin);
    void critic_update(int family, int twin);
    void actor_critic_grad(int family, int twin);
    void critic_action_grad(int family, int twin);
    // Policy sample on b_obs_ with noise eps_, the critics' action gradients and the actor
    // gradients g1_ (and g2_ with two families); actor_loss_[f] = J_f.
    void actor_gradients(int families, float alpha);
    // The stage-2 step check (core/rl/agent_step_check.cpp). actor_params_ holds the step just
    // taken from actor_start_; backtracks it until the batch's safety passes restrict_check.
    void check_actor_step();
    // pi_det(s) on the batch with actor parameters `params`, into `act` (batch x act_dim).
    void batch_actions(const float *params, float *act);
    // -mean over the batch of min_k Q1_k(s, a) for the actions in chk_act_.
    double batch_safety_loss_of_actions();
    // RMS distance of the actions in `act` (batch x act_dim) from the stage-1 policy's in
    // chk_ref_act_.
    double batch_distance_from_stage1(const float *act) const;
    // pi_det(s) on the batch at the step's start (actor_start_), computed once per step.
    const float *start_actions(StepCheckRefs &refs);
    // Whether the step in actor_params_ passes the check (restrict_check, restrict_trust);
    // fills the references at the step's start in `refs` when it needs them.
    bool step_passes(StepCheckRefs &refs);
    // The batch's safety loss of the actor at the step's start, computed once per step.
    double safety_at_start(StepCheckRefs &refs);
    // restrict_check=drift's rule for a step whose batch safety loss is `loss`.
    bool drift_passes(StepCheckRefs &refs, double loss, double tol);
    void check_forward(int family, int twin);  // a thread-pool task: family is always 0
    // The weights (and their transpose) of twin `twin` of critic `family` that the actor's
    // gradients and the step check read: stage 1's frozen safety critic while there is one
    // (restrict_critic=frozen in stage 2), else the training critic.
    const float *restriction_params(int family, int twin) const;
    const float *restriction_transposed(int family, int twin);
    // Whether config c in stage `stage` reads a frozen safety critic (restrict_critic).
    bool wants_frozen_critic(const AgentConfig &c, int stage) const;
    // A new copy of the safety twins if `want` (wants_frozen_critic) and there is none yet,
    // else an empty one; the only part of changing the key or the stage that can throw.
    FrozenCritic frozen_critic_for(bool want) const;
    void transpose_frozen(FrozenCritic &f) const;  // f.transposed from f.params
    // Keeps, replaces (by a present `fresh`) or drops (want false) the frozen copy.
    void adopt_frozen_critic(bool want, FrozenCritic &fresh) noexcept;
    float transition_reward(int family, size_t index) const;
    // Fills reward_ for buffer slots [first, last) from the stored values.
    void store_rewards(size_t first, size_t last);
    float terminal_value(int family, size_t index) const;
    bool bootstraps(int family, size_t index) const;
    void run_twins(int families, void (Agent::*fn)(int, int));
    Safety make_safety(float value) const;
    // Runs the safety twins on n rows (actions NULL: the deterministic policy's); q0 and q1
    // receive each twin's outputs. Stack scratch only.
    void safety_twins(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                      float *q0, float *q1) const;
    void query_with(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                    Safety *out) const;
    void policy_action(const QueryWeights &w, const float *obs, float *action) const;
    // After a gradient step: publishes every publish_every-th (skipped if no slot is free).
    void publish_after_step();
    void fit_twin(int family, int twin);
    // The safety critic's half weights from its float ones, if query_precision=half.
    void refresh_query_weights();
    // Copies rows observations (row-major) into out, scaled by obs_scale.
    void scale_obs(const float *in, float *out, size_t rows) const;
    // The same with a snapshot's scale (the query path; w.scaled must hold).
    void scale_rows(const QueryWeights &w, const float *in, float *out, size_t rows) const;

    int obs_dim_, act_dim_;
    AgentConfig config_;
    bool serving_ = false;
    std::string trained_env_;
    Calibration calibration_;
    WeightBoard board_;
    int64_t steps_since_publish_ = 0;
    // fit_safety_critic's arguments for its twin tasks.
    const float *fit_y_ = nullptr;
    Adam *fit_adam_ = nullptr;
    float fit_lr_ = 0;
    int stage_ = 1;
    Rng rng_;
    ThreadPool pool_;

    MlpLayout actor_layout_;
    Floats actor_params_, g1_, g2_, e_;
    Adam actor_adam_;   // stage 1
    Adam actor_adam2_;  // stage 2 (rate lr_actor_stage2): moments of g2 (restrict_space=step)
                        // or of e* (restrict_space=gradient)
    Floats d2_;
    Floats actor_stage1_;  // the actor when stage 2 began: the check, trust region, anchor
    Floats actor_start_;   // the actor before the current stage-2 step
    // Scratch of the step check and restrict_anchor: the deterministic actions, those of the
    // stage-1 policy, those at the step's start and the safety twins' values.
    Floats chk_act_, chk_ref_act_, chk_start_act_, chk_q_[2];
    StepCheckCounters check_counters_;
    GateCounters gate_counters_;
    uint64_t stage2_steps_ = 0;  // gradient steps taken in stage 2
    MlpWorkspace actor_ws_;      // training batch
    MlpWorkspace actor_ws_one_;  // act()
    TwinCritic critic_[2];       // 0 safety (or the trade-off critic), 1 navigation
    // restrict_critic=frozen in stage 2: the safety twins when stage 2 began (or when the key
    // was last set to frozen during stage 2); else not present.
    FrozenCritic frozen_q1_;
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
