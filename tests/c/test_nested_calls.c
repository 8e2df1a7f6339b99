/* Calls from inside host code (docs: cac_progress_fn in cac.h). While cac_train, cac_certify
 * or cac_calibrate runs host code (a progress callback, a host environment's callbacks), every
 * call that would change or write out its agent, or step, reset or restore its environment,
 * is BAD_STATE naming the call and the holder, and changes nothing: the run ends with the
 * step counts and the checkpoint bytes of the same run without those calls. The reading calls
 * work from there, other handles take every call, and a handle destroyed from inside is freed
 * when the call holding it returns. */
#define _POSIX_C_SOURCE 200809L

#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

#define TRAIN_STEPS 300
#define WARMUP 50
#define PROGRESS_EVERY 100
/* a gradient step after every environment step from the warm-up's last on: 50 .. 300 */
#define GRADIENT_STEPS (TRAIN_STEPS - WARMUP + 1)

static const char *kAgent =
    "actor_hidden=16;critic_hidden=16;batch=16;buffer=2000;warmup=50;progress_every=100";
static const char *kCart = "max_steps=50";

typedef struct nested {
    cac_agent *agent, *other_agent; /* the agent of the running call, and a free one */
    cac_env *env, *other_env;       /* likewise */
    const char *holder;             /* the running call, as messages name it */
    char path[128];
    int calls;
    uint64_t env_steps_seen[8];
} nested;

/* "CALL: the agent is in use by HOLDER" */
static const char *in_use(char *buf, size_t cap, const char *call, const char *what,
                          const char *holder) {
    snprintf(buf, cap, "%s: the %s is in use by %s", call, what, holder);
    return buf;
}

/* Every call that changes or writes out the held agent: BAD_STATE, nothing written. */
static void refused_agent_calls(nested *s, int with_env_calls) {
    char m[160];
    float obs[OBS] = {0.1f, 0.0f, 0.02f, 0.0f}, act[ACT] = {0.5f};
    cac_calibration cal;
    host_tr tr;
    const char *h = s->holder;

    make_transition(&tr);
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_train", "agent", h),
               cac_train(s->agent, s->other_env, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_certify", "agent", h),
               cac_certify(s->agent, s->other_env, 1000, NULL, NULL, NULL));
    fill_sentinel(&cal, sizeof cal);
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_calibrate", "agent", h),
               cac_calibrate(s->agent, s->other_env, 100, 5, 0.9, &cal));
    CHECK(is_sentinel(&cal, sizeof cal));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_save", "agent", h),
               cac_agent_save(s->agent, s->path));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_export", "agent", h),
               cac_agent_export(s->agent, s->path));
    CHECK(access(s->path, F_OK) != 0); /* neither wrote a file */
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_set_options", "agent", h),
               cac_agent_set_options(s->agent, "epsilon=0.5"));
    if (!with_env_calls) return; /* the rest: the cac_train case */
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_set_stage", "agent", h),
               cac_agent_set_stage(s->agent, 2));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_update", "agent", h),
               cac_agent_update(s->agent, 1));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_agent_observe", "agent", h),
               cac_agent_observe(s->agent, &tr.t));
    act[0] = 0.5f;
    EXPECT_ERR(CAC_ERR_BAD_STATE,
               in_use(m, sizeof m, "cac_agent_act (deterministic=0)", "agent", h),
               cac_agent_act(s->agent, obs, OBS, 0, act, ACT));
    CHECK(act[0] == 0.5f);
}

/* The reading calls on the held agent and environment, and every call on free handles. */
static void allowed_calls(nested *s, const cac_train_stats *stats) {
    float obs[2 * OBS] = {0.1f, 0.0f, 0.02f, 0.0f, -0.3f, 0.1f, -0.01f, 0.2f};
    float act[ACT], nominal[ACT] = {0.9f};
    cac_safety q[2];
    cac_shield_info si;
    cac_train_stats st;
    cac_eval_result ev;
    size_t o = 0, a = 0, n = 0;
    double state[64];
    char json[512];
    int stage = 0, exported = -1;

    EXPECT_OK(cac_query_safety(s->agent, obs, OBS, NULL, 0, &q[0]));
    EXPECT_OK(cac_query_safety_batch(s->agent, 2, obs, OBS, NULL, 0, q));
    EXPECT_OK(cac_shield(s->agent, obs, OBS, nominal, ACT, act, &si));
    CHECK(act[0] >= -1.0f && act[0] <= 1.0f);
    EXPECT_OK(cac_agent_act(s->agent, obs, OBS, 1, act, ACT));
    CHECK(act[0] >= -1.0f && act[0] <= 1.0f);
    EXPECT_OK(cac_agent_stats(s->agent, &st));
    CHECK(st.env_steps == stats->env_steps && st.gradient_steps == stats->gradient_steps);
    EXPECT_OK(cac_agent_stats_sized(s->agent, &st, sizeof st));
    EXPECT_OK(cac_agent_get_stage(s->agent, &stage));
    CHECK(stage == 1);
    EXPECT_OK(cac_agent_dims(s->agent, &o, &a));
    CHECK(o == OBS && a == ACT);
    EXPECT_OK(cac_agent_is_exported(s->agent, &exported));
    CHECK(exported == 0);
    /* a free environment: two deterministic episodes of the held agent */
    EXPECT_OK(cac_evaluate(s->agent, s->other_env, 2, &ev));
    CHECK(ev.episodes == 2);
    /* the held environment may be read */
    EXPECT_OK(cac_env_dims(s->env, &o, &a));
    EXPECT_OK(cac_env_describe(s->env, json, sizeof json, &n));
    CHECK(strstr(json, "\"cartpole\"") != NULL);
    EXPECT_OK(cac_env_get_state(s->env, state, 64, &n));
    CHECK(n == 16); /* 12 header values and x, v, theta, omega */
    /* a free agent takes every call, even a nested training */
    EXPECT_OK(cac_agent_set_options(s->other_agent, "epsilon=0.1"));
    EXPECT_OK(cac_train(s->other_agent, s->other_env, 1, 20, NULL, NULL));
    EXPECT_OK(cac_agent_stats(s->other_agent, &st));
    CHECK(st.env_steps == 20 * (uint64_t)s->calls);
}

/* Every call that would step, reset, restore or drive the held environment: BAD_STATE. */
static void refused_env_calls(nested *s) {
    char m[160];
    float obs[OBS], act[ACT] = {0.0f};
    double state[64];
    size_t n = 0;
    cac_step_info info;
    cac_eval_result ev;
    cac_env_state_callbacks scb;
    const char *h = s->holder;

    memset(&scb, 0, sizeof scb);
    EXPECT_OK(cac_env_get_state(s->env, state, 64, &n));
    fill_sentinel(obs, sizeof obs);
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_reset", "env", h),
               cac_env_reset(s->env, obs, OBS));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_step", "env", h),
               cac_env_step(s->env, act, ACT, obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_set_state", "env", h),
               cac_env_set_state(s->env, state, n, obs, OBS));
    CHECK(is_sentinel(obs, sizeof obs));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_set_state_callbacks", "env", h),
               cac_env_set_state_callbacks(s->env, &scb));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_train", "env", h),
               cac_train(s->other_agent, s->env, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_evaluate", "env", h),
               cac_evaluate(s->agent, s->env, 1, &ev));
}

static int on_train_progress(void *user, const cac_train_stats *stats) {
    nested *s = (nested *)user;
    if (s->calls < 8) s->env_steps_seen[s->calls] = stats->env_steps;
    ++s->calls;
    refused_agent_calls(s, 1);
    refused_env_calls(s);
    allowed_calls(s, stats);
    return 0;
}

static int on_certify_progress(void *user, const cac_train_stats *stats) {
    nested *s = (nested *)user;
    float obs[OBS] = {0.1f, 0.0f, 0.02f, 0.0f};
    cac_safety q;
    (void)stats;
    ++s->calls;
    refused_agent_calls(s, 0);
    EXPECT_OK(cac_query_safety(s->agent, obs, OBS, NULL, 0, &q));
    return 0;
}

/* cac_train and cac_certify with nested calls from their progress callbacks, against the same
 * runs without them. */
static void test_progress_callbacks(void) {
    cac_agent *a = NULL, *ref = NULL, *other = NULL;
    cac_env *cart = NULL, *ref_cart = NULL, *spare = NULL;
    cac_train_stats st, ref_st;
    nested s;
    char saved[128], ref_saved[128];
    int i;

    memset(&s, 0, sizeof s);
    tmp_name(s.path, sizeof s.path, "refused.cac");
    tmp_name(saved, sizeof saved, "nested.cac");
    tmp_name(ref_saved, sizeof ref_saved, "reference.cac");
    EXPECT_OK(cac_agent_create(OBS, ACT, kAgent, 11, &a));
    EXPECT_OK(cac_agent_create(OBS, ACT, kAgent, 11, &ref));
    EXPECT_OK(cac_agent_create(OBS, ACT, kAgent, 12, &other));
    EXPECT_OK(cac_env_create("cartpole", kCart, 21, &cart));
    EXPECT_OK(cac_env_create("cartpole", kCart, 21, &ref_cart));
    EXPECT_OK(cac_env_create("cartpole", kCart, 22, &spare));
    if (!a || !ref || !other || !cart || !ref_cart || !spare) goto done;
    s.agent = a;
    s.other_agent = other;
    s.env = cart;
    s.other_env = spare;

    s.holder = "cac_train";
    EXPECT_OK(cac_train(a, cart, 1, TRAIN_STEPS, on_train_progress, &s));
    EXPECT_OK(cac_train(ref, ref_cart, 1, TRAIN_STEPS, NULL, NULL));
    CHECK(s.calls == TRAIN_STEPS / PROGRESS_EVERY);
    for (i = 0; i < 3; ++i) CHECK(s.env_steps_seen[i] == (uint64_t)(i + 1) * PROGRESS_EVERY);
    EXPECT_OK(cac_agent_stats(a, &st));
    EXPECT_OK(cac_agent_stats(ref, &ref_st));
    CHECK(st.env_steps == TRAIN_STEPS && st.gradient_steps == GRADIENT_STEPS);
    CHECK(ref_st.env_steps == TRAIN_STEPS && ref_st.gradient_steps == GRADIENT_STEPS);
    CHECK(st.episodes == ref_st.episodes && st.episodes > 0);
    /* weights, moments, buffer, RNG, options: bit for bit those of the run without the calls */
    EXPECT_OK(cac_agent_save(a, saved));
    EXPECT_OK(cac_agent_save(ref, ref_saved));
    CHECK(same_file_bytes(saved, ref_saved));
    /* and the environments are where each other's are */
    {
        double x[64], y[64];
        size_t nx = 0, ny = 0;
        EXPECT_OK(cac_env_get_state(cart, x, 64, &nx));
        EXPECT_OK(cac_env_get_state(ref_cart, y, 64, &ny));
        CHECK(nx == ny && memcmp(x, y, nx * sizeof(double)) == 0);
    }

    /* cac_certify: one report after the rollouts (10000 steps), one after the 1000 fit steps */
    s.holder = "cac_certify";
    s.calls = 0;
    EXPECT_OK(cac_certify(a, cart, 10000, "gradient_steps=1000;branch=0;starts=8",
                          on_certify_progress, &s));
    EXPECT_OK(
        cac_certify(ref, ref_cart, 10000, "gradient_steps=1000;branch=0;starts=8", NULL, NULL));
    CHECK(s.calls == 2);
    EXPECT_OK(cac_agent_save(a, saved));
    EXPECT_OK(cac_agent_save(ref, ref_saved));
    CHECK(same_file_bytes(saved, ref_saved));

    /* after the calls the handles are free again */
    EXPECT_OK(cac_agent_set_options(a, "epsilon=0.2"));
    EXPECT_OK(cac_agent_update(a, 1));
    EXPECT_OK(cac_agent_stats(a, &st));
    CHECK(st.gradient_steps == GRADIENT_STEPS + 1);
    {
        float obs[OBS];
        EXPECT_OK(cac_env_reset(cart, obs, OBS));
    }

done:
    remove(saved);
    remove(ref_saved);
    remove(s.path);
    cac_agent_destroy(a);
    cac_agent_destroy(ref);
    cac_agent_destroy(other);
    cac_env_destroy(cart);
    cac_env_destroy(ref_cart);
    cac_env_destroy(spare);
}

/* ---- a host environment whose step callback calls back into the library ---------------- */

typedef struct calling_env {
    point_env p;
    cac_agent *agent; /* the agent driven through this environment, or NULL */
    cac_env *self, *spare;
    const char *holder;   /* the call that steps this environment */
    int tried;            /* steps that made the nested calls */
    int destroy_self;     /* 1: the first step destroys its own environment */
    int destroyed_during; /* the destroy callback's count right after that call */
} calling_env;

static int calling_step(void *user, const float *action, float *next_obs, float *barrier,
                        float *lyapunov, int *terminated, int *goal_reached) {
    calling_env *c = (calling_env *)user;
    char m[160];
    if (c->tried == 0) {
        float obs[1], act[1] = {0.0f};
        cac_step_info info;
        cac_calibration cal;
        cac_safety q;
        ++c->tried;
        /* this environment is held by the call stepping it */
        EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_step", "env", c->holder),
                   cac_env_step(c->self, act, 1, obs, 1, &info));
        EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_env_reset", "env", c->holder),
                   cac_env_reset(c->self, obs, 1));
        if (c->agent) {
            obs[0] = 0.2f;
            EXPECT_ERR(CAC_ERR_BAD_STATE,
                       in_use(m, sizeof m, "cac_agent_set_options", "agent", c->holder),
                       cac_agent_set_options(c->agent, "epsilon=0.5"));
            EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_calibrate", "agent", c->holder),
                       cac_calibrate(c->agent, c->spare, 100, 5, 0.9, &cal));
            EXPECT_ERR(CAC_ERR_BAD_STATE, in_use(m, sizeof m, "cac_train", "agent", c->holder),
                       cac_train(c->agent, c->spare, 1, 10, NULL, NULL));
            EXPECT_OK(cac_query_safety(c->agent, obs, 1, NULL, 0, &q));
        }
        if (c->destroy_self) {
            cac_env_destroy(c->self);
            c->destroyed_during = c->p.destroyed;
        }
    }
    return point_step(&c->p, action, next_obs, barrier, lyapunov, terminated, goal_reached);
}

static cac_env *calling_env_create(calling_env *c) {
    cac_env_callbacks cb = point_callbacks();
    cac_env *e = NULL;
    cb.step = calling_step; /* the point's reset and destroy take c as its point_env p */
    EXPECT_OK(cac_env_create_custom(&cb, c, &e));
    c->self = e;
    return e;
}

/* cac_calibrate holds agent and environment while a host step callback calls back. */
static void test_environment_callbacks(void) {
    calling_env c, spare_c;
    cac_agent *a = NULL;
    cac_env *e, *spare;
    cac_calibration cal;

    memset(&c, 0, sizeof c);
    memset(&spare_c, 0, sizeof spare_c);
    spare_c.tried = 1; /* a plain point environment */
    e = calling_env_create(&c);
    spare = calling_env_create(&spare_c);
    EXPECT_OK(cac_agent_create(1, 1, "actor_hidden=16;critic_hidden=16", 31, &a));
    if (!a || !e || !spare) goto done;
    c.agent = a;
    c.spare = spare;
    c.holder = "cac_calibrate";
    EXPECT_OK(cac_calibrate(a, e, 100, 5, 0.9, &cal));
    CHECK(c.tried == 1);
    CHECK(cal.states == 100 && cal.horizon == 5);
    CHECK(cal.epsilon == 0.05); /* the refused set_options changed nothing */
    EXPECT_OK(cac_agent_calibration(a, &cal));
    CHECK(cal.epsilon == 0.05);

done:
    cac_agent_destroy(a);
    cac_env_destroy(e);
    cac_env_destroy(spare);
    CHECK(c.p.destroyed == 1 && spare_c.p.destroyed == 1);
}

static int stop_and_destroy(void *user, const cac_train_stats *stats) {
    calling_env *c = (calling_env *)user;
    (void)stats;
    cac_env_destroy(c->self);
    cac_agent_destroy(c->agent);
    c->destroyed_during = c->p.destroyed;
    return 1;
}

/* A handle destroyed from inside the call holding it is freed when that call returns. */
static void test_deferred_destroy(void) {
    calling_env c;
    cac_env *e;
    cac_agent *a = NULL;
    float obs[1], act[1] = {0.5f};
    cac_step_info info;

    /* from a step callback, during a plain cac_env_step */
    memset(&c, 0, sizeof c);
    c.holder = "cac_env_step";
    c.destroy_self = 1;
    e = calling_env_create(&c);
    if (!e) return;
    EXPECT_OK(cac_env_reset(e, obs, 1));
    EXPECT_OK(cac_env_step(e, act, 1, obs, 1, &info));
    CHECK(c.tried == 1);
    CHECK(c.destroyed_during == 0); /* still alive inside */
    CHECK(c.p.destroyed == 1);      /* freed on return */
    CHECK(c.p.steps == 1);

    /* from a progress callback: agent and environment of cac_train */
    memset(&c, 0, sizeof c);
    c.tried = 1;
    e = calling_env_create(&c);
    EXPECT_OK(cac_agent_create(1, 1, "actor_hidden=16;critic_hidden=16;warmup=10;progress_every=25",
                               32, &a));
    if (!e || !a) return;
    c.agent = a;
    EXPECT_OK(cac_train(a, e, 1, 100, stop_and_destroy, &c));
    CHECK(c.destroyed_during == 0);
    CHECK(c.p.destroyed == 1);
    CHECK(c.p.steps == 25); /* stopped at the first report */
}

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_nested_calls_%ld_", (long)getpid());
    test_progress_callbacks();
    test_environment_callbacks();
    test_deferred_destroy();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
