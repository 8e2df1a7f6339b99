/*
 * Environment state through the public header, as a host uses it: the size protocol of
 * cac_env_get_state, bit-identical replays from a restored state on cartpole and auv_pool
 * (across a truncation and the reset after it), the error codes of cac_env_set_state with
 * the argument named by cac_last_error() and nothing changed, and a host environment's state
 * callbacks on a small 1-D system written here.
 *
 * Plain C99.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "c_check.h"
#include "cac/cac.h"

#define HEADER 12 /* the header of every state: kind, version, running, steps, 8 RNG halves */

/* ---- rollouts ------------------------------------------------------------------------ */

/* The fixed action of step k of a run. */
static float action_at(size_t k) {
    return (float)(0.6 * sin(0.37 * (double)k) + 0.2 * cos(1.3 * (double)k));
}

typedef struct trace {
    float *obs;                       /* m rows of obs_dim: after each step or reset */
    cac_step_info *infos;             /* m rows (zero for a reset) */
    int truncations, resets, running; /* running: whether the last call left it running */
} trace;

/* m calls from the env's current point: a step with action_at(k0 + k) while the episode
 * runs, else a reset. `running` says whether the env runs at the start. */
static trace run(cac_env *env, size_t obs_dim, size_t k0, size_t m, int running) {
    trace t;
    size_t k;
    t.obs = (float *)calloc(m * obs_dim, sizeof(float));
    t.infos = (cac_step_info *)calloc(m, sizeof(cac_step_info));
    t.truncations = t.resets = 0;
    for (k = 0; k < m; ++k) {
        float *obs = t.obs + k * obs_dim;
        if (!running) {
            EXPECT_OK(cac_env_reset(env, obs, obs_dim));
            ++t.resets;
            running = 1;
        } else {
            const float a = action_at(k0 + k);
            cac_step_info *info = &t.infos[k];
            EXPECT_OK(cac_env_step(env, &a, 1, obs, obs_dim, info));
            t.truncations += info->truncated;
            running = !(info->terminated || info->truncated);
        }
    }
    t.running = running;
    return t;
}

static void free_trace(trace *t) {
    free(t->obs);
    free(t->infos);
}

static int same_info(const cac_step_info *a, const cac_step_info *b) {
    return memcmp(&a->r1, &b->r1, sizeof(float)) == 0 &&
           memcmp(&a->r2, &b->r2, sizeof(float)) == 0 &&
           memcmp(&a->barrier, &b->barrier, sizeof(float)) == 0 &&
           memcmp(&a->lyapunov, &b->lyapunov, sizeof(float)) == 0 &&
           a->terminated == b->terminated && a->truncated == b->truncated &&
           a->unsafe == b->unsafe && a->collided == b->collided &&
           a->goal_reached == b->goal_reached;
}

static int same_trace(const trace *a, const trace *b, size_t obs_dim, size_t m) {
    size_t k;
    if (memcmp(a->obs, b->obs, m * obs_dim * sizeof(float)) != 0) return 0;
    for (k = 0; k < m; ++k)
        if (!same_info(&a->infos[k], &b->infos[k])) return 0;
    return a->truncations == b->truncations && a->resets == b->resets;
}

static size_t state_size(const cac_env *env) {
    size_t n = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "state", cac_env_get_state(env, NULL, 0, &n));
    return n;
}

static double *state_of(const cac_env *env, size_t n) {
    double *s = (double *)calloc(n, sizeof(double));
    size_t written = 0;
    EXPECT_OK(cac_env_get_state(env, s, n, &written));
    CHECK(written == n);
    return s;
}

static cac_env *make_env(const char *name, const char *options, uint64_t seed) {
    cac_env *env = NULL;
    EXPECT_OK(cac_env_create(name, options, seed, &env));
    return env;
}

/* An env reset and advanced n calls; *running says whether it still runs. */
static cac_env *advanced(const char *name, const char *options, uint64_t seed, size_t n,
                         float *last_obs, int *running) {
    cac_env *env = make_env(name, options, seed);
    size_t obs_dim = 0, act_dim = 0;
    trace t;
    EXPECT_OK(cac_env_dims(env, &obs_dim, &act_dim));
    EXPECT_OK(cac_env_reset(env, last_obs, obs_dim));
    t = run(env, obs_dim, 0, n, 1);
    memcpy(last_obs, t.obs + (n - 1) * obs_dim, obs_dim * sizeof(float));
    *running = t.running;
    free_trace(&t);
    return env;
}

/* ---- size protocol ------------------------------------------------------------------- */

static void test_size_protocol(void) {
    cac_env *cp = make_env("cartpole", NULL, 1), *auv = make_env("auv_pool", NULL, 1);
    size_t n = 12345;
    double buf[16];
    float obs[17];
    size_t k;
    EXPECT_OK(cac_env_reset(cp, obs, 4));
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "state is NULL", cac_env_get_state(cp, NULL, 0, &n));
    CHECK(n == HEADER + 4);
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "state", cac_env_get_state(cp, NULL, 100, NULL));
    for (k = 0; k < 16; ++k) buf[k] = -3.0;
    n = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_get_state(cp, buf, 15, &n));
    CHECK(n == 16);
    CHECK(buf[0] == -3.0 && buf[15] == -3.0); /* untouched */
    n = 0;
    EXPECT_OK(cac_env_get_state(cp, buf, 16, &n));
    CHECK(n == 16);
    CHECK(buf[0] == 1.0 && buf[1] == 1.0 && buf[2] == 1.0 && buf[3] == 0.0);
    CHECK((float)buf[HEADER] == obs[0] && (float)buf[HEADER + 2] == obs[2]);
    EXPECT_OK(cac_env_get_state(cp, buf, 16, NULL));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_get_state(NULL, buf, 16, &n));
    /* auv_pool: 14 entries before the 9 obstacles of 5 entries each. */
    n = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "state", cac_env_get_state(auv, NULL, 0, &n));
    CHECK(n == HEADER + 14 + 5 * 9);
    cac_env_destroy(cp);
    cac_env_destroy(auv);
}

/* ---- round trips ----------------------------------------------------------------------- */

static void check_round_trip(const char *name, const char *options, size_t n, size_t m) {
    float snap_obs[64], obs[64];
    int running = 0;
    cac_env *env = advanced(name, options, 7, n, snap_obs, &running);
    cac_env *fresh = make_env(name, options, 4242);
    cac_env *targets[2];
    size_t obs_dim = 0, act_dim = 0, size, i;
    double *snap;
    trace ref;
    EXPECT_OK(cac_env_dims(env, &obs_dim, &act_dim));
    size = state_size(env);
    snap = state_of(env, size);
    ref = run(env, obs_dim, n, m, running);
    CHECK(ref.truncations >= 1); /* the replay crosses a truncation ... */
    CHECK(ref.resets >= 1);      /* ... and the reset after it */
    targets[0] = env;
    targets[1] = fresh;
    for (i = 0; i < 2; ++i) {
        double *again;
        trace t;
        memset(obs, 0, sizeof obs);
        EXPECT_OK(cac_env_set_state(targets[i], snap, size, obs, obs_dim));
        CHECK(memcmp(obs, snap_obs, obs_dim * sizeof(float)) == 0);
        again = state_of(targets[i], size);
        CHECK(memcmp(again, snap, size * sizeof(double)) == 0);
        free(again);
        t = run(targets[i], obs_dim, n, m, running);
        CHECK(same_trace(&t, &ref, obs_dim, m));
        free_trace(&t);
    }
    /* The control: the fresh env from its own reset goes elsewhere. */
    {
        cac_env *other = make_env(name, options, 4242);
        trace t;
        EXPECT_OK(cac_env_reset(other, obs, obs_dim));
        t = run(other, obs_dim, n, m, 1);
        CHECK(memcmp(t.obs, ref.obs, m * obs_dim * sizeof(float)) != 0);
        free_trace(&t);
        cac_env_destroy(other);
    }
    free_trace(&ref);
    free(snap);
    cac_env_destroy(env);
    cac_env_destroy(fresh);
}

/* ---- errors -------------------------------------------------------------------------- */

/* set_state with `bad` must fail with `want` naming `needle`, and change neither the
 * caller's obs nor the env's state. */
static void check_rejected_at(int line, cac_env *env, const double *bad, size_t len, size_t obs_dim,
                              cac_status want, const char *needle) {
    const size_t n = state_size(env);
    double *before = state_of(env, n), *after;
    float obs[64];
    size_t k;
    int untouched = 1;
    for (k = 0; k < 64; ++k) obs[k] = -9.0f;
    check_status_at(line, "cac_env_set_state(bad)", cac_env_set_state(env, bad, len, obs, obs_dim),
                    want, needle);
    for (k = 0; k < obs_dim; ++k) untouched &= obs[k] == -9.0f;
    CHECK(untouched);
    after = state_of(env, n);
    CHECK(memcmp(before, after, n * sizeof(double)) == 0);
    free(before);
    free(after);
}
#define CHECK_REJECTED(env, bad, len, obs_dim, want, needle) \
    check_rejected_at(__LINE__, env, bad, len, obs_dim, want, needle)

static double *copy_of(const double *s, size_t n) {
    double *c = (double *)malloc(n * sizeof(double));
    memcpy(c, s, n * sizeof(double));
    return c;
}

static void test_cartpole_errors(void) {
    float last[4], obs[4];
    int running;
    cac_env *env = advanced("cartpole", "max_steps=15", 3, 5, last, &running);
    cac_env *twin = advanced("cartpole", "max_steps=15", 3, 5, last, &running);
    const size_t n = state_size(env);
    double *s = state_of(env, n), *bad = copy_of(s, n);
    trace ref, t;
    size_t k;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_set_state(NULL, s, n, obs, 4));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "state", cac_env_set_state(env, NULL, n, obs, 4));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_env_set_state(env, s, n, NULL, 4));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_set_state(env, s, n, obs, 5));
    CHECK_REJECTED(env, s, n - 1, 4, CAC_ERR_SIZE_MISMATCH, "len");
    bad[HEADER + 1] = NAN;
    CHECK_REJECTED(env, bad, n, 4, CAC_ERR_NONFINITE, "state[13]");
    bad[HEADER + 1] = s[HEADER + 1];
    bad[0] = 2.0; /* auv_pool's tag */
    CHECK_REJECTED(env, bad, n, 4, CAC_ERR_INVALID_ARG, "kind");
    bad[0] = s[0];
    bad[HEADER] = 2.5; /* beyond x_threshold 2.4 */
    CHECK_REJECTED(env, bad, n, 4, CAC_ERR_INVALID_ARG, "state x");
    bad[HEADER] = s[HEADER];
    for (k = 4; k < HEADER; ++k) bad[k] = 0.0;
    CHECK_REJECTED(env, bad, n, 4, CAC_ERR_INVALID_ARG, "rng");
    /* The env still follows its twin. */
    ref = run(twin, 4, 5, 40, running);
    t = run(env, 4, 5, 40, running);
    CHECK(same_trace(&t, &ref, 4, 40));
    free_trace(&ref);
    free_trace(&t);
    free(s);
    free(bad);
    cac_env_destroy(env);
    cac_env_destroy(twin);
}

static void test_auv_errors(void) {
    float last[17];
    int running;
    cac_env *env = advanced("auv_pool", "max_steps=25", 3, 6, last, &running);
    cac_env *twin = advanced("auv_pool", "max_steps=25", 3, 6, last, &running);
    const size_t n = state_size(env), e = HEADER, o = HEADER + 14;
    double *s = state_of(env, n), *bad = copy_of(s, n);
    trace ref, t;
    CHECK(n == HEADER + 14 + 45);
    bad[e] = 5.5; /* outside the pool [-5, 5] */
    CHECK_REJECTED(env, bad, n, 17, CAC_ERR_INVALID_ARG, "state x");
    /* On obstacle 0's centre: in contact. */
    bad[e] = s[o];
    bad[e + 1] = s[o + 1];
    CHECK_REJECTED(env, bad, n, 17, CAC_ERR_INVALID_ARG, "contact");
    memcpy(bad, s, n * sizeof(double));
    bad[e + 13] = 8; /* the obstacle count */
    CHECK_REJECTED(env, bad, n, 17, CAC_ERR_INVALID_ARG, "obstacles");
    bad[e + 13] = s[e + 13];
    bad[0] = 1.0; /* cartpole's tag */
    CHECK_REJECTED(env, bad, n, 17, CAC_ERR_INVALID_ARG, "kind");
    ref = run(twin, 17, 6, 60, running);
    t = run(env, 17, 6, 60, running);
    CHECK(same_trace(&t, &ref, 17, 60));
    free_trace(&ref);
    free_trace(&t);
    free(s);
    free(bad);
    cac_env_destroy(env);
    cac_env_destroy(twin);
}

/* ---- a host environment: x on a line, moved by the action ----------------------------- */

typedef struct line {
    double x;
    int sets; /* accepted set_state calls */
} line;

static void line_outputs(double x, float *obs, float *barrier, float *lyapunov) {
    *obs = (float)x;
    *barrier = (float)(1.0 - x * x);
    *lyapunov = (float)(x * x);
}

static int line_reset(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    line *l = (line *)user;
    l->x = (double)(seed % 1000) / 2000.0;
    line_outputs(l->x, obs, barrier, lyapunov);
    return 0;
}

static int line_step(void *user, const float *action, float *obs, float *barrier, float *lyapunov,
                     int *terminated, int *goal_reached) {
    line *l = (line *)user;
    l->x += 0.05 * (double)action[0];
    line_outputs(l->x, obs, barrier, lyapunov);
    *terminated = fabs(l->x) > 1.0;
    *goal_reached = 0;
    return 0;
}

static int line_get(void *user, double *state) {
    state[0] = ((line *)user)->x;
    return 0;
}

static int line_set(void *user, const double *state, float *obs, float *barrier, float *lyapunov) {
    line *l = (line *)user;
    if (fabs(state[0]) > 1.0) return 1; /* outside this system's world */
    l->x = state[0];
    ++l->sets;
    line_outputs(l->x, obs, barrier, lyapunov);
    return 0;
}

static void test_host_env(void) {
    line l = {0.0, 0};
    cac_env_callbacks cb;
    cac_env_state_callbacks sc;
    cac_env *env = NULL, *cp = make_env("cartpole", NULL, 1);
    double s[HEADER + 1], before[HEADER + 1];
    float obs, ref[8];
    const float a = 1.0f;
    cac_step_info info;
    size_t n = 777, k;

    memset(&cb, 0, sizeof cb);
    cb.obs_dim = cb.act_dim = cb.n_barriers = 1;
    cb.max_episode_steps = 100;
    cb.reset = line_reset;
    cb.step = line_step;
    EXPECT_OK(cac_env_create_custom(&cb, &l, &env));
    EXPECT_OK(cac_env_reset(env, &obs, 1));

    /* Without state callbacks there is no state. */
    EXPECT_ERR(CAC_ERR_BAD_STATE, "cac_env_set_state_callbacks",
               cac_env_get_state(env, s, HEADER + 1, &n));
    CHECK(n == 777);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "state", cac_env_get_state(env, NULL, 0, &n));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "state", cac_env_set_state(env, s, HEADER + 1, &obs, 1));

    /* The installation's own errors. */
    sc.state_size = 1;
    sc.get_state = line_get;
    sc.set_state = line_set;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "callbacks", cac_env_set_state_callbacks(env, NULL));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_set_state_callbacks(NULL, &sc));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "host environments", cac_env_set_state_callbacks(cp, &sc));
    sc.get_state = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "get_state", cac_env_set_state_callbacks(env, &sc));
    sc.get_state = line_get;
    sc.set_state = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "set_state", cac_env_set_state_callbacks(env, &sc));
    sc.set_state = line_set;
    sc.state_size = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "state_size", cac_env_set_state_callbacks(env, &sc));
    sc.state_size = (size_t)CAC_MAX_ENV_STATE + 1;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "state_size", cac_env_set_state_callbacks(env, &sc));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "state", cac_env_get_state(env, NULL, 0, &n));

    sc.state_size = 1;
    EXPECT_OK(cac_env_set_state_callbacks(env, &sc));
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "state", cac_env_get_state(env, NULL, 0, &n));
    CHECK(n == HEADER + 1);

    /* Round trip: state after 3 steps, 8 more recorded, restored, replayed. */
    for (k = 0; k < 3; ++k) EXPECT_OK(cac_env_step(env, &a, 1, &obs, 1, &info));
    EXPECT_OK(cac_env_get_state(env, s, HEADER + 1, &n));
    CHECK(s[0] == 3.0); /* the host kind's tag */
    CHECK(s[3] == 3.0); /* steps */
    CHECK(s[HEADER] == l.x);
    for (k = 0; k < 8; ++k) {
        EXPECT_OK(cac_env_step(env, &a, 1, &obs, 1, &info));
        ref[k] = obs;
    }
    EXPECT_OK(cac_env_set_state(env, s, HEADER + 1, &obs, 1));
    CHECK(l.sets == 1);
    CHECK(obs == (float)s[HEADER]);
    for (k = 0; k < 8; ++k) {
        EXPECT_OK(cac_env_step(env, &a, 1, &obs, 1, &info));
        CHECK(memcmp(&obs, &ref[k], sizeof obs) == 0);
    }

    /* The host refuses x = 3: INVALID_ARG, nothing changed on either side. */
    EXPECT_OK(cac_env_get_state(env, before, HEADER + 1, &n));
    s[HEADER] = 3.0;
    obs = -9.0f;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "set_state callback rejected",
               cac_env_set_state(env, s, HEADER + 1, &obs, 1));
    CHECK(obs == -9.0f);
    CHECK(l.sets == 1);
    EXPECT_OK(cac_env_get_state(env, s, HEADER + 1, &n));
    CHECK(memcmp(s, before, sizeof s) == 0);
    /* The library's own checks come before the host sees the state. */
    s[2] = 7.0; /* running flag */
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "running", cac_env_set_state(env, s, HEADER + 1, &obs, 1));
    CHECK(l.sets == 1);

    cac_env_destroy(env);
    cac_env_destroy(cp);
}

int main(void) {
    test_size_protocol();
    check_round_trip("cartpole", "max_steps=15", 9, 60);
    check_round_trip("auv_pool", "max_steps=25", 17, 90);
    test_cartpole_errors();
    test_auv_errors();
    test_host_env();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed != 0;
}
