// Every setting of an agent, parsed from the options text of cac_agent_create. The keys,
// defaults and ranges are documented in include/cac/cac.h; agent_config.cpp is the one
// place that reads them.
#ifndef CAC_CORE_AGENT_CONFIG_H
#define CAC_CORE_AGENT_CONFIG_H

#include <cstdint>
#include <string>
#include <vector>

#include "core/rl/restrict.h"

namespace cac {

enum class RestrictCheck { None, Step, Stage1, Drift };
enum class RestrictSpace { Step, Gradient };
enum class SafetyTargetAction { Mean, Sample };
enum class SafetyGradient { Loss, Critic };
enum class RestrictCritic { Live, Frozen };
// query_precision=auto resolves to one of these at parsing.
enum class QueryPrecision { Float, Half };
enum class ShieldGate { Action, State };
// What fails a stage-2 gate test episode: a step out of the safe set (some h_i < 0) or a
// collision; or only an ending that cac_evaluate's collision_rate counts (contact, or a
// termination out of the safe set), which is what auv_pool's Table II counts.
enum class GateFailure { Unsafe, Collision };

// The defaults live in the option table (core/rl/agent_options.cpp), which fills every field.
struct AgentConfig {
    std::vector<int> actor_hidden;
    std::vector<int> critic_hidden;
    // Per-dimension factors applied to observations before the networks see them (empty:
    // none), for inputs whose natural ranges differ a lot (cart-pole's angle in radians).
    std::vector<double> obs_scale{};
    // obs_scale=auto (default): the environment's own scale (sim/env.h), taken by the first
    // cac_train; an agent whose first data comes another way gets none. Resolved, the
    // options text holds the values, so checkpoints and later calls see them.
    bool obs_scale_auto{};
    double gamma{}, tau{};
    int batch{};
    int64_t buffer{};
    int64_t warmup{};
    int updates_per_step{};
    // cac_train's gradient steps come after every steps_per_update-th environment step.
    int steps_per_update{};
    double lr_actor{}, lr_critic{}, lr_alpha{};
    double lr_actor_stage2{};  // the actor's rate in stage 2
    // If > 0, that rate falls linearly to 0 over this many stage-2 gradient steps (those of
    // stage2_critic_warmup included) and then stays there, so the policy settles instead of
    // wandering with the critics' noise.
    int64_t lr_actor_stage2_decay{};
    // lr_actor_stage2_decay=auto (default): the environment's, resolved at each cac_train
    // while still auto (0, a constant rate, when it has none).
    bool lr_actor_stage2_decay_auto{};
    // The stage-2 actor rate after `stage2_steps` stage-2 gradient steps.
    double stage2_actor_rate(uint64_t stage2_steps) const;
    // If > 0, cac_train's stage-2 safety gate (core/loop/stage2_gate.h): every
    // stage2_gate_every environment steps the deterministic policy runs this many test
    // episodes of the training environment from start states fixed for the call, and an
    // actor that keeps fewer of them safe than the last accepted one is put back to it.
    int64_t stage2_gate{};
    // stage2_gate=auto (default): the environment's, resolved at each cac_train while auto.
    bool stage2_gate_auto{};
    int64_t stage2_gate_every{};
    // The gate also puts back an actor as safe as the accepted one that ends fewer test
    // episodes at the goal.
    bool stage2_gate_goal{};
    GateFailure stage2_gate_failure{};
    // stage2_gate_temperature=restore: the gate puts the entropy temperature back with the
    // actor; keep (default): the temperature keeps the updates made while a rejected actor
    // trained.
    bool stage2_gate_restore_temperature{};
    // stage2_gate_floor=stage1: whenever the gate draws start states it also tests the stage-1
    // actor on them, and puts it back if it keeps more safe than the actor it was given.
    bool stage2_gate_floor_stage1{};
    // If > 0, the gate draws new start states after this many tests (0: once per call).
    int64_t stage2_gate_redraw{};
    // If > 0, a failed actor is tried again at 1/2, 1/4, ... of its step from the accepted one,
    // this many times, before it is put back.
    int64_t stage2_gate_backtracks{};
    double alpha_init{};
    double target_entropy{};
    double alpha0{}, beta0{};
    // The navigation rewards see l^lyapunov_power instead of l (1: l itself). A power below 1
    // steepens the cost next to the goal, where a quadratic l is flat: with l = (x - 2)^2,
    // power 0.5 prices a cart resting 0.2 from its target at 0.2 rather than 0.04 per unit
    // of beta0. Still a Lyapunov function: the power is increasing and keeps l = 0 at the goal.
    double lyapunov_power{};
    // lyapunov_power=auto (default): the environment's, resolved like obs_scale=auto.
    bool lyapunov_power_auto{};
    // l^lyapunov_power.
    double navigation_lyapunov(double l) const;
    // Whether a key is still at auto, waiting for an environment (Agent::resolve_env_defaults).
    bool has_auto_keys() const;
    RestrictConfig restrict {};
    // Where the stage-2 restriction acts: on the Adam step of the navigation gradient
    // (Step, default), so the first-order guarantee e.g1 >= c holds for the step actually
    // taken, or on the raw gradients with e* fed to Adam (Gradient).
    RestrictSpace restrict_space{};
    // What an actor step of stage 2 must keep, checked on the batch it was computed from
    // (core/rl/agent_step_check.cpp). The first-order rule e.g1 >= c guards J1 only for small
    // steps; the check backtracks the step (halving it up to restrict_backtracks times, else
    // no step) until the batch's safety loss, -mean min Q1(s, pi_det(s)), is at most a
    // reference plus restrict_tolerance * V_max. Stage1 (default): the reference is the
    // larger of that loss before the step and that of the policy stage 2 started from, so
    // stage 2 may spend safety it gained but never fall below stage 1's on the batch. Step:
    // the loss before the step. Drift: the rise of that loss since stage 1, divided by
    // 1 - gamma, is at most restrict_tolerance * V_max for the whole of stage 2, or the step
    // does not raise the loss. None: the first-order rule alone (the paper's). restrict=none,
    // the unrestricted baseline, checks nothing.
    RestrictCheck restrict_check{};
    double restrict_tolerance{};
    // If > 0, a trust region around the stage-1 policy: a stage-2 step is also halved until
    // the RMS, over the batch and the action's entries, of pi_det(s) - pi_stage1(s) is at
    // most this (actions in [-1, 1]). The safety check compares Q1 values, and Q1 is
    // optimistic about states the new policy has not yet visited; this bound does not
    // depend on the critic. 0: off (the paper's setting).
    double restrict_trust{};
    // If > 0, the stage-2 actor loss J2 adds this times the batch's mean, over rows and the
    // action's entries, of (pi_det(s) - pi_stage1(s))^2: a pull back toward the stage-1
    // policy that a large enough navigation gain overcomes, where restrict_trust's hard
    // bound stops the policy at its radius. 0: off (the paper's setting).
    double restrict_anchor{};
    int restrict_backtracks{};
    int64_t stage2_critic_warmup{};  // first stage-2 steps: critics only, actor and alpha hold
    // At a termination in an unsafe state, the navigation target adds the return of staying
    // there forever, gamma * (-beta0 l(s') / (1 - gamma)), instead of nothing: otherwise
    // non-positive navigation rewards make ending the episode early look best.
    bool unsafe_terminal_value{};
    // If >= 0, the Lyapunov value used for that staying return instead of l(s') (e.g. the
    // largest l over the safe set, so that no unsafe ending looks cheap).
    double unsafe_terminal_lyapunov{};
    // unsafe_terminal_lyapunov=auto (default): the environment's largest Lyapunov value over
    // its safe set, resolved like obs_scale=auto (-1 when the environment does not know it).
    bool unsafe_terminal_lyapunov_auto{};
    // A termination in a safe state (every h_i(s') >= 0; auv_pool's goal reached in the
    // safe set) ends the navigation return, but for the safety critic (of a cac agent) it is
    // no failure: its target bootstraps there as at the time limit. Treated as terminal,
    // reaching the goal would cost the certificate every later r1, as a collision does, and
    // stage 1 and the restricted update would both steer away from the goal.
    bool safe_termination_bootstraps{};
    // g1 of the restricted update: the gradient of J1 (with its entropy term, as the paper
    // writes it: Loss) or of the safety critic term alone, E[-min Q1] (Critic): J1 and J2
    // share the entropy term, which otherwise dominates g1 once Q1 is flat.
    SafetyGradient safety_gradient{};
    // The safety critic the restriction and the step check read in stage 2: the one that
    // keeps training (Live, the paper's) or a copy of it frozen when stage 2 begins, or when
    // the key is set during stage 2 (Frozen), which values an action by what the policy of
    // that moment can do after it rather than by the policy being constrained. The
    // certificate is always the training one.
    RestrictCritic restrict_critic{};
    // Next action in the safety critic's target: a sample of the policy (Sample, SAC's) or
    // its deterministic action (Mean), so that Q1 estimates the deterministic policy whose
    // certificate V1(s) = Q1(s, pi_det(s)) reports.
    SafetyTargetAction safety_target_action{};
    // Keep the entropy temperature that stage 1 ended with through stage 2.
    bool stage2_fixed_alpha{};
    bool tradeoff{};  // reward=tradeoff:X
    double tradeoff_x{};
    double epsilon{};
    // cac_shield keeps the host's action, or a point toward it, only when its certificate
    // clears the certified threshold by this much; the policy's own action needs the
    // threshold alone. The calibration speaks for the policy's states and actions, and a
    // shield that rides the threshold with other actions visits states it never drew.
    double shield_margin{};
    // shield_gate=state: other actions only where V1 itself is certified, since the
    // calibration tested the policy's value at states (docs/safety-runtime.md).
    ShieldGate shield_gate{};
    // Safety queries read the safety critic's inner weights stored as half (core/nn/half.h)
    // instead of float: query_precision=half, or auto where that pays (agent_options.cpp).
    QueryPrecision query_precision{};
    bool query_half() const { return query_precision == QueryPrecision::Half; }
    bool backup_entropy{};
    bool timelimit_terminal{};
    int64_t max_steps{};
    int threads{};
    int64_t progress_every{};
    // Gradient steps between publications of the weights the queries read (core/rl/weight_board.h).
    int64_t publish_every{};
    // Options text with every key at its effective value; parsing it gives this config.
    std::string canonical;

    // V_max of the certificate: the discounted sum of the largest safety reward, r1 = 1 at
    // every step (docs/method.md, "The certificate").
    double v_max() const;
};

// The longest options text an agent may have (canonical form), saved and loaded alike.
constexpr size_t kMaxOptionsBytes = size_t(1) << 16;

// Parses the options text (NULL/"" = defaults); throws Error(CAC_ERR_INVALID_ARG) naming
// the key on any bad pair.
AgentConfig parse_agent_config(const char *options, int obs_dim, int act_dim);

// `current` with the keys of `overrides` changed, for keys that may change on a live agent
// (those read afresh at every step: the stage-2 restriction, actor rate and schedules, the
// certificate's epsilon, cac_train's pacing). Any other key is CAC_ERR_INVALID_ARG naming
// it: network shapes, buffers, seeds and the other rates are fixed when the agent is made.
AgentConfig changed_agent_config(const AgentConfig &current, const char *overrides, int obs_dim,
                                 int act_dim);

}  // namespace cac

#endif
