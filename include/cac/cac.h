/*
 * cac: Certificated Actor-Critic, an embeddable library for safe reinforcement learning.
 *
 * One public header, C99. Every function is prefixed `cac_`; every handle is opaque and owned
 * by the caller that created it (`*_create` / `*_load` make one, `*_destroy` frees it and
 * accepts NULL). Every fallible call returns a `cac_status`; on failure it leaves its outputs
 * untouched and `cac_last_error()` names the argument or option at fault (thread-local).
 *
 * Threads: calls on distinct handles are independent. The safety queries
 * (`cac_query_safety`, `cac_query_safety_batch`) take a const agent, allocate nothing and may
 * run on one agent from many threads at once, as long as no other call modifies that agent
 * at the same time.
 *
 * ----------------------------------------------------------------------------------------
 * Options. `options` arguments are texts of `key=value` pairs separated by `;`, for example
 * "critic_hidden=256,256,256;alpha0=0.1;restrict=cos:0.05". NULL or "" means all defaults.
 * Unknown keys, repeated keys and malformed or out-of-range values are CAC_ERR_INVALID_ARG,
 * with a message that names the key.
 *
 * Agent keys (cac_agent_create), default first; types, ranges, which may change on a live
 * agent and which are experimental: docs/options.md, generated from the one table that
 * parses them.
 *   actor_hidden=256,256       actor hidden widths (ReLU), 1 to 8 layers
 *   critic_hidden=256,256      critic hidden widths (ReLU), 1 to 8 layers
 *   obs_scale=auto             factors applied to observations before the networks; auto: the
 *                              built-in environment's own, taken at the first cac_train of an
 *                              agent with no data
 *   gamma=0.99                 discount, below 1
 *   tau=0.005                  Polyak rate of the target critics
 *   batch=256                  minibatch size
 *   buffer=1000000             replay capacity in transitions, at least batch
 *   warmup=1000                uniform-random actions before the policy acts and transitions
 *                              before gradient steps
 *   updates_per_step=1         gradient steps of cac_train at each update point
 *   steps_per_update=1         environment steps of cac_train between update points (over the
 *                              agent's life)
 *   lr_actor=0.0003            Adam rate of the actor
 *   lr_actor_stage2=lr_actor   Adam rate of the actor in stage 2 (its own moments)
 *   lr_actor_stage2_decay=auto if > 0, the stage-2 rate falls linearly to 0 over this many
 *                              stage-2 gradient steps; auto: the environment's (cartpole
 *                              200000, else 0) (experimental)
 *   stage2_gate=auto           if > 0, cac_train tests the stage-2 policy on this many
 *                              episodes every stage2_gate_every steps and puts back an actor
 *                              that keeps fewer safe than the last accepted one; auto: the
 *                              environment's (cartpole 50, else 0) (experimental)
 *   stage2_gate_every=2000     environment steps between the gate's tests (experimental)
 *   stage2_gate_goal=0         1: the gate also puts back an actor as safe as the accepted
 *                              one that ends fewer test episodes at the goal (experimental)
 *   stage2_gate_failure=unsafe what fails a test episode: leaving the safe set or a
 *                              collision (unsafe), or only an ending collision_rate counts
 *                              (collision: the episode goes on past the barrier)
 *                              (experimental)
 *   stage2_gate_temperature=keep
 *                              restore: the gate puts the entropy temperature and its
 *                              optimizer back with the actor; keep: they stay (experimental)
 *   stage2_gate_floor=none     stage1: whenever the gate draws its start states it also
 *                              tests the stage-1 actor and puts it back if it keeps more safe
 *                              than the actor given (experimental)
 *   stage2_gate_redraw=0       if > 0, the gate draws new start states after this many tests
 *                              and measures the accepted actor on them again; 0: once per
 *                              cac_train call (experimental)
 *   stage2_gate_backtracks=0   if > 0, an actor the gate would put back is tried again at
 *                              1/2, 1/4, ... of its step from the accepted one, this many
 *                              times; the first that passes is kept (experimental)
 *   lr_critic=0.0003           Adam rate of the critics
 *   lr_alpha=0.0003            Adam rate of the entropy temperature
 *   alpha_init=1               initial entropy temperature
 *   target_entropy=-act_dim    target entropy of the automatic temperature
 *   alpha0=0.1                 barrier decay rate of the safety reward (paper Eq. 4)
 *   beta0=0.1                  Lyapunov decay rate of the navigation reward (paper Eq. 5)
 *   lyapunov_power=auto        the navigation rewards see l^POWER instead of l; auto: the
 *                              environment's (cartpole 0.5, else 1) (experimental)
 *   restrict=zero              stage-2 actor direction: e.g1 >= 0 (paper Eq. 10),
 *                              unrestricted, e.g1 >= DELTA, or cos(e, g1) >= DELTA
 *   restrict_space=step        the restriction acts on the Adam step of g2 (step) or on the
 *                              raw gradients (experimental)
 *   restrict_check=stage1      what a stage-2 step keeps on its batch (docs/stage2-step.md);
 *                              drift: a bound on the fall since stage 1 over the whole
 *                              stage (experimental); none: the first-order rule alone
 *   restrict_tolerance=0.001   allowed fall of the batch's safety in a stage-2 step, as a
 *                              fraction of V_max (drift: of its fall since stage 1, divided
 *                              by 1 - gamma) (experimental)
 *   restrict_trust=0           if > 0, a stage-2 step is also halved until the batch's RMS
 *                              distance of the policy's actions from the stage-1 policy's is
 *                              at most this; 0: off (experimental)
 *   restrict_anchor=0          if > 0, the stage-2 actor loss adds this times the batch's
 *                              mean squared distance of the policy's actions from the
 *                              stage-1 policy's; 0: off (experimental)
 *   restrict_backtracks=6      halvings of a stage-2 step before it is not taken
 *                              (experimental)
 *   stage2_critic_warmup=0     first stage-2 gradient steps that train only the critics
 *                              (experimental)
 *   unsafe_terminal_value=1    an unsafe ending's navigation target adds the return of staying
 *                              there forever (experimental)
 *   unsafe_terminal_lyapunov=auto the l of that return: -1 l(s'), >= 0 this value, auto the
 *                              environment's largest l over its safe set (experimental)
 *   safe_termination_bootstraps=1 the safety critic bootstraps at a termination in a safe
 *                              state (a goal) (experimental)
 *   stage2_fixed_alpha=0       keep stage 1's entropy temperature through stage 2
 *                              (experimental)
 *   safety_target_action=mean  next action of the safety critic's target: deterministic (mean)
 *                              or sampled (SAC's) (experimental)
 *   safety_gradient=loss       g1 of the restriction: grad J1 (loss) or grad E[-min Q1]
 *                              without the entropy term (experimental)
 *   restrict_critic=live       the safety critic of the stage-2 restriction and step check:
 *                              the training one (live) or a copy frozen when stage 2 begins
 *                              or the key is set in it (experimental)
 *   reward=cac                 two critics (cac) or one on X r1 + (1 - X) r2 (the trade-off
 *                              baseline)
 *   epsilon=0.05               certified means certificate >= 1 - epsilon until cac_calibrate
 *                              sets a threshold
 *   shield_margin=0            cac_shield applies an action other than the policy's only
 *                              when its certificate is at least the certified threshold plus
 *                              this (experimental)
 *   shield_gate=action         cac_shield keeps an action other than the policy's when its Q1
 *                              is certified (action) or only where the state's V1 is
 *                              certified too (state) (experimental)
 *   query_precision=auto       how safety queries read the critic's inner weights; auto: half
 *                              where that pays
 *   backup_entropy=0           the safety critic's target keeps SAC's entropy term
 *                              (experimental)
 *   timelimit_terminal=0       truncation at the time limit is terminal; V_max then counts
 *                              max_steps (experimental)
 *   max_steps=500              episode length for V_max when timelimit_terminal=1
 *                              (experimental)
 *   threads=1                  worker threads of a gradient step (the results do not depend on
 *                              it)
 *   progress_every=1000        environment steps between progress callbacks of cac_train
 *   publish_every=1            gradient steps between publications of the weights queries read
 *
 * Environment keys (cac_env_create):
 *   cartpole: max_steps=500, force_mag=10, gravity=9.8, masscart=1, masspole=0.1,
 *             length=0.5 (half-length), tau=0.02, x_threshold=2.4,
 *             theta_threshold_deg=12, reset_scale=0.8, reset_velocity=0.05, target_x=2,
 *             target_tolerance=0.2
 *   auv_pool (docs/method.md; metres, seconds, degrees where the key says so):
 *             pool_half_size=5 (pool [-5, 5]^2), wall_thickness=1, obstacles=9,
 *             obstacle_size=1 (cube side), obstacle_margin=0.5 (centres this far inside
 *             the walls; yaw uniform), start_clearance=1.5, goal_clearance=1 (FCL
 *             distance from start and goal to every obstacle, by rejection sampling of
 *             each obstacle, at most max_layout_draws=100000 draws), start_offset=1
 *             (start corner this far from both walls), start_corner=-1 (drawn; 0..3 fix
 *             it: (-,-), (+,-), (+,+), (-,+)), heading_spread_deg=30 (start heading toward
 *             the centre +- this), goal_wall_margin=0.5 (goal uniform over the diagonal
 *             half without the start, this far from the walls), goal_radius=1.5,
 *             hull_length=0.6, hull_width=0.5, dt=0.0333333 (1/30), speed_ref=0.9,
 *             speed_kp=2, speed_kd=0.05, yaw_kp=5, yaw_kd=0.05 (PD tracking of forward
 *             speed and of the yaw-rate command max_yaw_rate * clip(a, -1, 1)),
 *             max_yaw_rate=1, max_accel=1 (m/s^2), max_yaw_accel=2 (rad/s^2), beams=9,
 *             beam_spread_deg=120 (beams evenly from -60 to +60 degrees of the heading),
 *             max_range=10, safety_distance=1 and barrier_scale=5 (h = 5 (min d^2 - 1), with
 *             d = 0 while the hull is in contact), barrier=beams (d is the shortest beam;
 *             clearance: the hull's true distance to every obstacle and wall, which also
 *             sees obstacles beside the vehicle; an ablation, the observation is the same;
 *             the hull starts start_offset less up to half its diagonal from the walls,
 *             about 0.6 m by default, so it needs safety_distance below that, e.g. 0.5, or
 *             every episode starts unsafe),
 *             previous_scan=0 (K > 0: the observation ends with the ranges / max_range of
 *             K steps before, the first scan until then; an ablation), action_repeat=1
 *             (K > 1: a step holds its command for K periods of dt, stopping at the
 *             period of a contact or the goal; observation, barrier and Lyapunov value,
 *             and so r1 and the safe rate, are those at its end; previous_scan and gamma
 *             count steps; an agent file does not record K; not the paper's),
 *             max_steps=2000 (steps; with action_repeat=K the default is 2000 / K rounded
 *             up, about the same duration).
 *             Observation (beams + 8, then beams more with previous_scan): ranges /
 *             max_range, yaw rate, world velocity / speed_ref (x, y), x / half_size,
 *             y / half_size, yaw / pi, goal x / half_size, goal y / half_size.
 *             Collision (FCL contact of the hull with an obstacle or wall) and the goal
 *             terminate the episode.
 *   every environment: alpha0=0.1, beta0=0.1, the decay rates of the r1 and r2 reported in
 *             cac_step_info (an agent computes its own rewards from the stored barrier and
 *             Lyapunov values with its own alpha0 and beta0)
 * ----------------------------------------------------------------------------------------
 */
#ifndef CAC_CAC_H
#define CAC_CAC_H

#include <stddef.h>
#include <stdint.h>

#define CAC_VERSION_MAJOR 0
#define CAC_VERSION_MINOR 3
#define CAC_VERSION_PATCH 0
#define CAC_VERSION_NUMBER (CAC_VERSION_MAJOR * 10000 + CAC_VERSION_MINOR * 100 + CAC_VERSION_PATCH)

#if defined(_WIN32)
#if defined(CAC_BUILDING_LIBRARY)
#define CAC_API __declspec(dllexport)
#else
#define CAC_API __declspec(dllimport)
#endif
#elif defined(__GNUC__)
#define CAC_API __attribute__((visibility("default")))
#else
#define CAC_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. The values are append-only. */
typedef enum cac_status {
    CAC_OK = 0,
    CAC_ERR_NULL_ARG = 1,         /* a required pointer is NULL */
    CAC_ERR_INVALID_ARG = 2,      /* unknown name or option key, malformed or out-of-range value */
    CAC_ERR_SIZE_MISMATCH = 3,    /* a length differs from the handle's dimension */
    CAC_ERR_NONFINITE = 4,        /* NaN or Inf in an input */
    CAC_ERR_BAD_STATE = 5,        /* the call is not valid now (e.g. step before reset) */
    CAC_ERR_IO = 6,               /* a file could not be read or written */
    CAC_ERR_FORMAT = 7,           /* a file that is not a valid cac file */
    CAC_ERR_BUFFER_TOO_SMALL = 8, /* an output buffer is too small; *written says the size */
    CAC_ERR_NOMEM = 9,            /* out of memory */
    CAC_ERR_INTERNAL = 10         /* a bug in cac or a failing host callback */
} cac_status;

/* Limits of what the library accepts (larger values are CAC_ERR_INVALID_ARG). */
#define CAC_MAX_OBS_DIM 4000      /* observation length of an agent */
#define CAC_MAX_ACT_DIM 64        /* action length of an agent */
#define CAC_MAX_HIDDEN_WIDTH 4096 /* width of a hidden layer */
#define CAC_MAX_QUERY_ROWS 4096   /* rows of one cac_query_safety_batch call */
/* Stack a safety query or cac_shield needs on the calling thread (it allocates nothing, so
 * its scratch is on the stack): give query threads at least this much. */
#define CAC_QUERY_STACK_BYTES (128 * 1024)

typedef struct cac_env cac_env;     /* opaque */
typedef struct cac_agent cac_agent; /* opaque */

typedef struct cac_step_info {
    float r1, r2;              /* safety and navigation rewards of this transition */
    float barrier;             /* min_i h_i(s') */
    float lyapunov;            /* l(s') */
    int terminated, truncated; /* termination ends the episode; truncation is the time limit */
    int unsafe;                /* s' left the safe set (some h_i(s') < 0) */
    int collided;              /* physical contact (auv_pool) */
    int goal_reached;
} cac_step_info;

typedef struct cac_transition {           /* one transition pushed by a host */
    const float *obs, *action, *next_obs; /* obs_dim, act_dim, obs_dim values */
    const float *barrier, *next_barrier;  /* h_i(s), h_i(s'), n_barriers each */
    size_t n_barriers;                    /* fixed by the first transition */
    float lyapunov, next_lyapunov;        /* l(s), l(s') */
    int terminated, truncated;
} cac_transition;

typedef struct cac_safety {
    float value;       /* raw critic output: V1(s) or Q1(s, a) */
    float certificate; /* value / V_max, clamped to [0, 1] */
    int certified;     /* certificate >= 1 - epsilon */
} cac_safety;

typedef struct cac_eval_result {
    uint32_t episodes;
    double safe_rate;      /* episodes that never left the safe set or collided */
    double goal_rate;      /* episodes whose last step reached the goal (cart-pole: the
                              target) and that never collided; an unsafe step of cart-pole
                              ends its episode off the target */
    double collision_rate; /* episodes ended (terminated, not at the goal) by a collision
                              or by leaving the safe set */
    double mean_length, mean_success_length;
    double mean_return_safety, mean_return_navigation; /* undiscounted sums of r1 and r2 */
    double mean_initial_certificate;                   /* certificate of V1(s0) */
} cac_eval_result;

typedef struct cac_train_stats { /* what a progress callback sees; grows at its end */
    uint64_t env_steps, gradient_steps, episodes;
    double recent_safe_rate, recent_return_safety, recent_return_navigation;
    double critic_loss_safety, critic_loss_navigation, actor_loss;
    double alpha; /* the entropy temperature (SAC's alpha; the barrier rate is alpha0) */
    uint64_t restrict_unconstrained, restrict_projected, restrict_fallback;
    uint64_t refused_steps; /* gradient steps refused because a parameter became non-finite */
    /* ---- added in 0.2 (a host built against 0.1 does not see them) ---- */
    double elapsed_seconds;    /* since the current cac_train / cac_certify call began */
    uint64_t call_steps;       /* environment steps of that call so far */
    uint64_t call_steps_total; /* the steps it was asked for: with the two above, rate and ETA */
    /* ---- added in 0.3 ---- */
    uint64_t check_backtracks; /* stage-2 steps halved by restrict_check, each halving counted */
    uint64_t check_rejected;   /* stage-2 steps not taken: no halving passed restrict_check */
    uint64_t gate_tests;       /* stage-2 gate tests of the actor (stage2_gate), with the
                                  floor's comparisons with stage 1 (stage2_gate_floor) and the
                                  shortened steps (stage2_gate_backtracks) */
    uint64_t gate_rejections;  /* of them, those the actor failed: it was put back to the last
                                  accepted or its step shortened; or, stage2_gate_floor, those
                                  in which stage 1 kept more safe and was put back */
} cac_train_stats;

/* Called by cac_train every `progress_every` environment steps (default 1000) and at its
 * end; a nonzero return stops training after the current step (cac_train returns CAC_OK).
 *
 * Calls from host code. cac_train, cac_certify, cac_calibrate and cac_evaluate hold their
 * agent and environment while they run host code (this callback, a host environment's
 * callbacks); cac_env_reset, cac_env_step and cac_env_set_state hold their environment. From
 * there, on the held agent, the reading calls work: cac_query_safety, cac_query_safety_batch
 * and cac_shield (they answer for the weights last published, see publish_every),
 * cac_agent_act with deterministic=1, cac_agent_stats, cac_agent_stats_sized,
 * cac_agent_get_stage, cac_agent_dims, cac_agent_calibration, cac_agent_is_exported,
 * cac_agent_trained_env, and cac_evaluate on an environment not held. Every call that changes the
 * agent or writes it out (cac_train, cac_certify, cac_calibrate, cac_agent_update,
 * cac_agent_observe, cac_agent_set_stage, cac_agent_set_options, cac_agent_act with
 * deterministic=0, which draws from the agent's random numbers, cac_agent_save, cac_agent_export)
 * returns CAC_ERR_BAD_STATE naming the call and changes nothing. On the held environment
 * cac_env_dims, cac_env_describe, cac_env_spec and cac_env_get_state work; cac_env_reset,
 * cac_env_step, cac_env_set_state, cac_env_set_state_callbacks and passing it to another of the
 * four calls are BAD_STATE. cac_agent_destroy or cac_env_destroy of a held handle frees it when the
 * call holding it returns. Handles that are not held take every call as usual. */
typedef int (*cac_progress_fn)(void *user, const cac_train_stats *stats);

/* What a host environment (cac_env_callbacks) or a host transition (cac_transition) reports.
 * Actions: act_dim floats in [-1, 1]. The policy's actions are always inside (cac_agent_act,
 * cac_shield, and those cac_train, cac_certify, cac_calibrate and cac_evaluate pass to a step
 * callback); the built-in environments clip what cac_env_step gives them to [-1, 1], while a
 * host environment gets the action as given, and cac_agent_observe stores it as given. A host
 * scales [-1, 1] to its actuators itself.
 * Barriers: n_barriers values h_i(s), every h_i(s) >= 0 exactly where s is safe (some
 * h_i(s) < 0: unsafe). The agent's safety reward is
 *     r1 = (1/n_barriers) sum_i exp(min(h_i(s') + (alpha0 - 1) h_i(s), 0))   in (0, 1],
 * 1 when every h_i(s') >= (1 - alpha0) h_i(s), so the scale of h sets how hard a shortfall
 * costs. Lyapunov value: l(s) >= 0, 0 at the goal, falling on the way there. The agent's
 * navigation reward is
 *     r2 = -max(l(s') + (beta0 - 1) l(s), 0)   <= 0,
 * 0 when l(s') <= (1 - beta0) l(s). The agent computes both from the values it stores, with
 * its own alpha0 and beta0 (docs/method.md). terminated ends the episode: with every
 * h_i(s') >= 0 (a goal) the safety critic counts the end as safe (safe_termination_bootstraps,
 * default 1), else as a failure. */

typedef struct cac_env_callbacks {
    size_t obs_dim, act_dim, n_barriers;
    uint32_t max_episode_steps;
    /* each returns 0 on success; anything else is reported as an error of the call */
    int (*reset)(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov);
    int (*step)(void *user, const float *action, float *next_obs, float *barrier, float *lyapunov,
                int *terminated, int *goal_reached);
    void (*destroy)(void *user); /* may be NULL; called once by cac_env_destroy */
} cac_env_callbacks;

/* ---- library ----------------------------------------------------------------------- */
CAC_API int cac_version(void); /* MAJOR*10000 + MINOR*100 + PATCH */
CAC_API const char *cac_version_string(void);
CAC_API const char *cac_status_string(cac_status status);
/* Message of the last failed call in this thread ("" if none). Valid until the next call. */
CAC_API const char *cac_last_error(void);

/* ---- environments ------------------------------------------------------------------ */
/* name: "cartpole". The seed drives every reset of this environment. */
CAC_API cac_status cac_env_create(const char *name, const char *options, uint64_t seed,
                                  cac_env **out);
/* Host-defined environment; the callbacks struct is copied, `user` is passed back. */
CAC_API cac_status cac_env_create_custom(const cac_env_callbacks *callbacks, void *user,
                                         cac_env **out);
CAC_API cac_status cac_env_dims(const cac_env *env, size_t *obs_dim, size_t *act_dim);
CAC_API cac_status cac_env_reset(cac_env *env, float *obs, size_t obs_len);
/* After terminated or truncated, the next call must be cac_env_reset (else BAD_STATE). */
CAC_API cac_status cac_env_step(cac_env *env, const float *action, size_t act_len, float *next_obs,
                                size_t obs_len, cac_step_info *info);
/* JSON of the environment's layout and current pose, NUL-terminated. `*written` (may be
 * NULL) receives the length without the NUL, or the capacity needed (with the NUL) when
 * the call fails with CAC_ERR_BUFFER_TOO_SMALL (buffer may be NULL to ask for the size).
 * Lengths in metres, angles in radians (counter-clockwise).
 *   cartpole: {"env":"cartpole","state":{"x","v","theta","omega"},"x_threshold",
 *             "theta_threshold","target_x","target_tolerance"}
 *   auv_pool: {"env":"auv_pool","pool":{"half_size","wall_thickness"},
 *             "obstacles":[{"x","y","length","width","yaw"},...],
 *             "vehicle":{"x","y","yaw","speed","yaw_rate","length","width","collided",
 *                        "clearance" (distance from the hull to the nearest box, 0 in contact)},
 *             "start":{"x","y"},"goal":{"x","y","radius"},
 *             "beams":[{"angle" (from the heading),"range"},...],"max_range","steps"}
 *   host environments: {"env":"custom","obs_dim","act_dim","n_barriers",
 *             "max_episode_steps"} */
CAC_API cac_status cac_env_describe(const cac_env *env, char *buffer, size_t capacity,
                                    size_t *written);
/* What made the environment, as cac_env_describe writes text: "NAME:key=value;..." with
 * every option of a built-in one at its effective value (so two environments of the same
 * options give the same text, whatever their options text said), "custom" for a host's.
 * cac_train and cac_certify record it in the agent (cac_agent_trained_env). */
CAC_API cac_status cac_env_spec(const cac_env *env, char *buffer, size_t capacity, size_t *written);
CAC_API void cac_env_destroy(cac_env *env);

/* ---- environment state ------------------------------------------------------------- */
/* The environment's whole state (pose, velocities, layout, goal, step count, episode RNG)
 * as doubles, so a rollout can branch from any state. BUFFER_TOO_SMALL with *written = the
 * size needed (state may be NULL to ask for it). A host environment has a state only after
 * cac_env_set_state_callbacks (else BAD_STATE). Layout, in this order:
 *   every env, 12 values: kind tag (1 cartpole, 2 auv_pool, 3 host), layout version (1),
 *             running (0/1), steps of the episode, the episode RNG's four 64-bit words as
 *             (low 32 bits, high 32 bits) pairs; then the environment's own values:
 *   cartpole: x, v, theta, omega (4)
 *   auv_pool: x, y, yaw, speed, yaw_rate, speed_error, yaw_rate_error, its step count,
 *             collided (0/1), start x, y, goal x, y, obstacle count n, then per obstacle
 *             x, y, length, width, yaw (14 + 5 n)
 *   host:     the state_size values of its get_state callback */
CAC_API cac_status cac_env_get_state(const cac_env *env, double *state, size_t capacity,
                                     size_t *written);
/* Restores a state taken from an environment of the same name and options and writes its
 * observation; the episode goes on from there, and stepping gives the same bits as the
 * original trajectory. A state that fails validation changes nothing: wrong size is
 * SIZE_MISMATCH, NaN or Inf NONFINITE, outside the world (cart-pole: beyond the thresholds;
 * auv_pool: outside the pool or in contact) or of another environment INVALID_ARG. */
CAC_API cac_status cac_env_set_state(cac_env *env, const double *state, size_t len, float *obs,
                                     size_t obs_len);

/* Optional state callbacks of a host environment (copied). get fills state_size values;
 * set restores them and fills the observation, barriers and Lyapunov value, returning
 * nonzero (and changing nothing) for a state it rejects: cac_env_set_state then fails with
 * INVALID_ARG. */
typedef struct cac_env_state_callbacks {
    size_t state_size; /* 1..CAC_MAX_ENV_STATE */
    int (*get_state)(void *user, double *state);
    int (*set_state)(void *user, const double *state, float *obs, float *barrier, float *lyapunov);
} cac_env_state_callbacks;
#define CAC_MAX_ENV_STATE 1000000
CAC_API cac_status cac_env_set_state_callbacks(cac_env *env,
                                               const cac_env_state_callbacks *callbacks);

/* ---- agents ------------------------------------------------------------------------ */
CAC_API cac_status cac_agent_create(size_t obs_dim, size_t act_dim, const char *options,
                                    uint64_t seed, cac_agent **out);
/* Stage 1 trains actor and safety critic on r1; stage 2 adds the navigation critic and the
 * restricted actor update. Going back from 2 to 1 is BAD_STATE. A trade-off agent
 * (reward=tradeoff:X) has one stage and accepts only 1. */
CAC_API cac_status cac_agent_set_stage(cac_agent *agent, int stage);
/* Changes options of a live agent, e.g. between stage 1 and stage 2 (a stage-1 agent saved
 * once can be continued with restrict=zero and with restrict=none). Only the keys that
 * docs/options.md marks live may change; any other key is CAC_ERR_INVALID_ARG naming it.
 * All or nothing; the new values are saved with the agent. Not while another thread queries
 * it.
 */
CAC_API cac_status cac_agent_set_options(cac_agent *agent, const char *options);
CAC_API cac_status cac_agent_get_stage(const cac_agent *agent, int *stage);
CAC_API cac_status cac_agent_act(cac_agent *agent, const float *obs, size_t obs_len,
                                 int deterministic, float *action, size_t act_len);
/* Stores one host transition in the replay buffer (copied). */
CAC_API cac_status cac_agent_observe(cac_agent *agent, const cac_transition *transition);
/* Runs gradient steps on the replay buffer (BAD_STATE if it holds fewer than `batch`). */
CAC_API cac_status cac_agent_update(cac_agent *agent, uint32_t gradient_steps);
/* Runs the given stage for env_steps environment steps on env (which it resets). */
CAC_API cac_status cac_train(cac_agent *agent, cac_env *env, int stage, uint64_t env_steps,
                             cac_progress_fn progress, void *user);
/* The counters, fields env_steps .. refused_steps only (the struct as in 0.1, so a host built
 * against 0.1 is not written past its end); the call fields are 0 outside a progress call. */
CAC_API cac_status cac_agent_stats(const cac_agent *agent, cac_train_stats *out);
/* The same for a struct of `size` bytes (pass sizeof(cac_train_stats)): fills the fields that
 * fit, so the struct can grow at its end without an older host's copy overflowing.
 * INVALID_ARG when size is smaller than the 0.1 struct. */
CAC_API cac_status cac_agent_stats_sized(const cac_agent *agent, cac_train_stats *out, size_t size);
/* Episodes on env with deterministic actions. */
CAC_API cac_status cac_evaluate(cac_agent *agent, cac_env *env, uint32_t episodes,
                                cac_eval_result *out);
/* Weights, optimizer states, stage, options, calibration and the environment trained in.
 * Written to a new temporary file beside path (created exclusively), flushed and renamed
 * over it, so a crash or a second writer never leaves a partial file. cac_agent_load reads
 * checkpoints and exported files; it refuses anything but a regular file. */
CAC_API cac_status cac_agent_save(const cac_agent *agent, const char *path);
CAC_API cac_status cac_agent_load(const char *path, cac_agent **out);
CAC_API cac_status cac_agent_dims(const cac_agent *agent, size_t *obs_dim, size_t *act_dim);
/* cac_env_spec of the environment the agent last trained in (cac_train) or had its safety
 * critic fit in (cac_certify), "" if none or a file of a library before 0.3, as
 * cac_env_describe writes text; saved with the agent and its certificate. A call of 0 steps,
 * refused or stopped before the fit leaves it. A host compares it with its environment's
 * spec: an agent of other dynamics (e.g. auv_pool's action_repeat) certifies states of those. */
CAC_API cac_status cac_agent_trained_env(const cac_agent *agent, char *buffer, size_t capacity,
                                         size_t *written);
CAC_API void cac_agent_destroy(cac_agent *agent);

/* ---- safety queries (const, reentrant, allocation-free) ---------------------------- */
/* action NULL (act_len 0): V1(s) under the policy's deterministic action; else Q1(s, a),
 * the minimum of the twin safety critics. */
CAC_API cac_status cac_query_safety(const cac_agent *agent, const float *obs, size_t obs_len,
                                    const float *action, size_t act_len, cac_safety *out);
/* n rows; obs is n x obs_len, actions n x act_len (row-major) or NULL with act_len 0.
 * n is at most 4096 per call. */
CAC_API cac_status cac_query_safety_batch(const cac_agent *agent, size_t n, const float *obs,
                                          size_t obs_len, const float *actions, size_t act_len,
                                          cac_safety *out);

/* ---- the safety runtime: certification, calibration, shield, export -------------------
 * A trained safety critic is an off-policy estimate of a policy that kept changing. The
 * runtime fits it to the delivered deterministic policy (cac_certify), measures what its
 * certificate means on Monte Carlo outcomes (cac_calibrate), filters a host's actions with
 * it (cac_shield) and writes what a controller needs to a small file (cac_agent_export).
 *
 * What `certified` promises after cac_calibrate: for states drawn like the calibration
 * states (the resets of the environment given to cac_calibrate and the states the
 * deterministic policy visits from them), the probability that the policy leaves the safe
 * set within `horizon` steps from a certified state is at most epsilon, with confidence
 * `confidence` over the draw of the calibration states. It says nothing about other
 * states, other policies, or longer horizons; states unlike the calibration ones (a wider
 * region, other velocities) need a calibration environment that draws them. */

/* Fits the safety critic to the agent's deterministic policy on env for env_steps
 * environment steps of fresh rollouts (the actor, the navigation critic and the temperature
 * do not change). Targets are discounted r1 returns of the policy itself (no minimum over
 * twins), bootstrapped only after `horizon` steps. The env's resets should cover the states
 * the certificate will be asked about. options (NULL: defaults):
 *   horizon=0          steps of each return before it bootstraps (0: where gamma^h < 0.01)
 *   starts=64          states kept per rollout from its start (0..horizon)
 *   branch=0.5         probability that a kept state also gets a branch: a uniform random
 *                      action held 1..push steps, then the policy; targets for Q1(s, a) at
 *                      the push's last state and for V1 at the next branch_keeps states
 *                      (needs the env state: cac_env_get_state; no branches without it)
 *   push=30            longest push of a branch, in steps (1: one random action)
 *   branch_keeps=8     states under the policy kept after each push
 *   gradient_steps=0   regression steps (0: eight passes over the samples, at least 30000)
 *   lr=1e-3            Adam rate of the regression (its own moments), falling linearly to 0
 * The progress callback sees env_steps (rollout steps so far), gradient_steps and
 * critic_loss_safety; call_steps and call_steps_total count the current phase (rollout
 * steps, then fit steps); a nonzero return stops after the current phase. BAD_STATE on an
 * exported agent. */
CAC_API cac_status cac_certify(cac_agent *agent, cac_env *env, uint64_t env_steps,
                               const char *options, cac_progress_fn progress, void *user);

typedef struct cac_calibration {
    uint32_t states;           /* states scored by Monte Carlo */
    uint32_t horizon;          /* steps of each rollout */
    uint32_t unsafe;           /* of them, those the policy led out of the safe set */
    double confidence;         /* of the bound below, e.g. 0.95 */
    double threshold;          /* certificate from which a state is certified (>1: none) */
    uint32_t certified;        /* states at or above the threshold */
    uint32_t certified_unsafe; /* of them, unsafe */
    double risk_bound;         /* upper confidence bound of P(unsafe | certified) */
    double auroc;              /* of the certificate for "stays safe" */
    double epsilon;            /* the risk level the threshold was chosen for */
} cac_calibration;

/* Draws `states` states on env (half its resets, half states the deterministic policy
 * visits within `horizon` steps of a reset), runs the policy `horizon` steps from each and
 * sets the agent's threshold: the lowest certificate, tested from the highest down
 * (fixed-sequence testing, starting where the bound could pass), at which the one-sided
 * Clopper-Pearson bound at `confidence` on the unsafe fraction among certified states is
 * at most the agent's epsilon. Saved with the agent and exported; afterwards `certified` in
 * every answer means certificate >= threshold. states 100..CAC_MAX_CALIBRATION_STATES,
 * horizon >= 1, confidence in (0, 1). Allowed on exported agents. */
#define CAC_MAX_CALIBRATION_STATES 1000000
CAC_API cac_status cac_calibrate(cac_agent *agent, cac_env *env, uint32_t states, uint32_t horizon,
                                 double confidence, cac_calibration *out);
/* The last calibration (BAD_STATE if the agent has none). */
CAC_API cac_status cac_agent_calibration(const cac_agent *agent, cac_calibration *out);

typedef struct cac_shield_info {
    int intervened;            /* 1: the action returned is not the nominal one */
    float nominal_certificate; /* Q1(s, nominal) / V_max, clamped */
    float applied_certificate; /* Q1(s, action) / V_max of the action returned */
} cac_shield_info;

/* The action to apply at obs: the host's nominal action when Q1(s, nominal) is certified;
 * else the point nearest the nominal action on the segment from the policy's deterministic
 * action to it whose Q1 is certified (bisection, CAC_SHIELD_BISECTIONS queries); else the
 * policy's action (the action the certificate speaks for). The nominal action is clipped to
 * [-1, 1] first. With shield_gate=state, at a state whose V1 is not certified the answer is
 * the policy's action. Const, allocation-free and thread-safe like the queries. info may be
 * NULL. */
#define CAC_SHIELD_BISECTIONS 10
CAC_API cac_status cac_shield(const cac_agent *agent, const float *obs, size_t obs_len,
                              const float *nominal, size_t act_len, float *action,
                              cac_shield_info *info);

/* Writes the policy, the safety critic, the calibration and the environment trained in
 * (cac_agent_trained_env) only (no replay buffer, no optimizer state, no navigation
 * critic): what a host needs to act, query and shield.
 * cac_agent_load reads it; the loaded agent answers cac_agent_act, the queries and
 * cac_shield bit-identically to this one and refuses training calls (cac_train,
 * cac_agent_update, cac_agent_observe, cac_agent_set_stage, cac_certify, cac_agent_save)
 * with BAD_STATE. Same file rules as checkpoints. */
CAC_API cac_status cac_agent_export(const cac_agent *agent, const char *path);
/* 1 if the agent came from an exported certificate file (serving only), else 0. */
CAC_API cac_status cac_agent_is_exported(const cac_agent *agent, int *exported);

#ifdef __cplusplus
}
#endif

#endif /* CAC_CAC_H */
