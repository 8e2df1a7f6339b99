/*
 * Every error rule of the C ABI (include/cac/cac.h, SPEC sections 3 and 6), exercised as a
 * host program would: for each failing call the status code, the message of cac_last_error()
 * and that the outputs and the handles are unchanged. Also checkpoint round trips and the
 * rejection of truncated, corrupted and foreign files.
 *
 * Plain C99 (plus POSIX for getpid, mkdir and directory listing). Temporary files are created
 * in the current directory with names unique to this process and removed at the end.
 */
#define _POSIX_C_SOURCE 200809L

#include <dirent.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cac/cac.h"

#include "c_check.h"

/* Sentinel filling: a byte pattern no call would produce by chance. */
#define SENTINEL 0xA5
static void fill_sentinel(void *p, size_t n) {
    memset(p, SENTINEL, n);
}
static int is_sentinel(const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; ++i)
        if (b[i] != SENTINEL) return 0;
    return 1;
}

/* A pointer value never returned by the library, to check that *out is left alone. */
#define AGENT_SENTINEL ((cac_agent *)(uintptr_t)0x5EA1u)
#define ENV_SENTINEL ((cac_env *)(uintptr_t)0x5EA2u)

/* ---- temporary files ------------------------------------------------------------------ */

static char g_prefix[64];

static void tmp_name(char *out, size_t cap, const char *what) {
    snprintf(out, cap, "%s%s", g_prefix, what);
}

static int write_bytes(const char *path, const unsigned char *data, size_t n) {
    FILE *f = fopen(path, "wb");
    size_t done;
    if (!f) return 0;
    done = n ? fwrite(data, 1, n, f) : 0;
    if (fclose(f) != 0) return 0;
    return done == n;
}

static unsigned char *read_bytes(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    size_t cap = 0, n = 0;
    if (!f) return NULL;
    for (;;) {
        size_t got;
        if (n == cap) {
            unsigned char *nb;
            cap = cap ? 2 * cap : 4096;
            nb = (unsigned char *)realloc(buf, cap);
            if (!nb) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = nb;
        }
        got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    fclose(f);
    *size = n;
    return buf;
}

static int same_file_bytes(const char *a, const char *b) {
    size_t na = 0, nb = 0;
    unsigned char *x = read_bytes(a, &na), *y = read_bytes(b, &nb);
    int same = x && y && na == nb && memcmp(x, y, na) == 0;
    free(x);
    free(y);
    return same;
}

/* Number of entries in the current directory whose name starts with `prefix`, except `except`
 * itself (may be NULL). */
static int count_entries_with_prefix(const char *prefix, const char *except) {
    DIR *d = opendir(".");
    struct dirent *e;
    int n = 0;
    if (!d) return -1;
    while ((e = readdir(d)) != NULL) {
        if (strncmp(e->d_name, prefix, strlen(prefix)) != 0) continue;
        if (except && strcmp(e->d_name, except) == 0) continue;
        ++n;
    }
    closedir(d);
    return n;
}

static uint32_t crc32_of(const unsigned char *data, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        c ^= data[i];
        for (k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
}

/* Rewrites the trailing little-endian CRC-32 of a cac file image. */
static void fix_crc(unsigned char *file, size_t n) {
    uint32_t c = crc32_of(file, n - 4);
    file[n - 4] = (unsigned char)(c & 0xFF);
    file[n - 3] = (unsigned char)((c >> 8) & 0xFF);
    file[n - 2] = (unsigned char)((c >> 16) & 0xFF);
    file[n - 1] = (unsigned char)((c >> 24) & 0xFF);
}

/* ---- deterministic host-side numbers ---------------------------------------------------- */

static uint64_t g_lcg = 0x9E3779B97F4A7C15u;
static float uniform_pm1(void) {
    g_lcg = g_lcg * 6364136223846793005u + 1442695040888963407u;
    return (float)((double)(g_lcg >> 11) / 9007199254740992.0 * 2.0 - 1.0);
}

/* ---- a host-defined environment: a 1-D point that must stay in [-1, 1] ------------------ */

typedef struct point_env {
    float x;
    int fail_reset;   /* nonzero: reset returns this */
    int fail_step_at; /* > 0: the step with this count returns -7 */
    int nan_step;     /* 1: step writes a NaN observation */
    int destroyed, resets, steps;
} point_env;

static int point_reset(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    point_env *p = (point_env *)user;
    ++p->resets;
    if (p->fail_reset) return p->fail_reset;
    p->x = (float)((double)(seed % 1000u) / 1000.0 - 0.5);
    obs[0] = p->x;
    barrier[0] = 1.0f - p->x * p->x;
    *lyapunov = p->x * p->x;
    return 0;
}

static int point_step(void *user, const float *action, float *next_obs, float *barrier,
                      float *lyapunov, int *terminated, int *goal_reached) {
    point_env *p = (point_env *)user;
    float a = action[0];
    ++p->steps;
    if (p->fail_step_at > 0 && p->steps >= p->fail_step_at) return -7;
    if (a > 1.0f) a = 1.0f;
    if (a < -1.0f) a = -1.0f;
    p->x += 0.1f * a;
    next_obs[0] = p->nan_step ? (float)NAN : p->x;
    barrier[0] = 1.0f - p->x * p->x;
    *lyapunov = p->x * p->x;
    *terminated = fabsf(p->x) > 1.0f;
    *goal_reached = fabsf(p->x) < 0.05f;
    return 0;
}

static void point_destroy(void *user) {
    ++((point_env *)user)->destroyed;
}

static cac_env_callbacks point_callbacks(void) {
    cac_env_callbacks cb;
    memset(&cb, 0, sizeof cb);
    cb.obs_dim = 1;
    cb.act_dim = 1;
    cb.n_barriers = 1;
    cb.max_episode_steps = 50;
    cb.reset = point_reset;
    cb.step = point_step;
    cb.destroy = point_destroy;
    return cb;
}

/* ---- transitions pushed by a host (cart-pole sized: obs 4, act 1, 2 barriers) ----------- */

#define OBS 4
#define ACT 1
#define NB 2

typedef struct host_tr {
    float obs[OBS], action[ACT], next_obs[OBS], barrier[NB], next_barrier[NB];
    cac_transition t;
} host_tr;

static void make_transition(host_tr *h) {
    int i;
    for (i = 0; i < OBS; ++i) h->obs[i] = uniform_pm1();
    for (i = 0; i < ACT; ++i) h->action[i] = uniform_pm1();
    for (i = 0; i < OBS; ++i) h->next_obs[i] = h->obs[i] + 0.05f * uniform_pm1();
    for (i = 0; i < NB; ++i) {
        h->barrier[i] = 1.0f - h->obs[i] * h->obs[i];
        h->next_barrier[i] = 1.0f - h->next_obs[i] * h->next_obs[i];
    }
    memset(&h->t, 0, sizeof h->t);
    h->t.obs = h->obs;
    h->t.action = h->action;
    h->t.next_obs = h->next_obs;
    h->t.barrier = h->barrier;
    h->t.next_barrier = h->next_barrier;
    h->t.n_barriers = NB;
    h->t.lyapunov = h->obs[0] * h->obs[0];
    h->t.next_lyapunov = h->next_obs[0] * h->next_obs[0];
    h->t.terminated = 0;
    h->t.truncated = 0;
}

static const char *kSmallAgent = "actor_hidden=16;critic_hidden=16;batch=8;buffer=100;warmup=0";

static cac_agent *small_agent(uint64_t seed) {
    cac_agent *a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT, kSmallAgent, seed, &a));
    return a;
}

static int same_safety(const cac_safety *a, const cac_safety *b) {
    return memcmp(&a->value, &b->value, sizeof(float)) == 0 &&
           memcmp(&a->certificate, &b->certificate, sizeof(float)) == 0 &&
           a->certified == b->certified;
}

/* ================================================================================== */

static void test_library(void) {
    char want[64];
    int codes[] = {CAC_OK,
                   CAC_ERR_NULL_ARG,
                   CAC_ERR_INVALID_ARG,
                   CAC_ERR_SIZE_MISMATCH,
                   CAC_ERR_NONFINITE,
                   CAC_ERR_BAD_STATE,
                   CAC_ERR_IO,
                   CAC_ERR_FORMAT,
                   CAC_ERR_BUFFER_TOO_SMALL,
                   CAC_ERR_NOMEM,
                   CAC_ERR_INTERNAL};
    size_t i, j;
    CHECK(cac_version() == CAC_VERSION_NUMBER);
    snprintf(want, sizeof want, "%d.%d.%d", CAC_VERSION_MAJOR, CAC_VERSION_MINOR,
             CAC_VERSION_PATCH);
    CHECK(cac_version_string() != NULL && strcmp(cac_version_string(), want) == 0);
    CHECK(cac_last_error() != NULL);
    /* Append-only values. */
    CHECK(CAC_OK == 0 && CAC_ERR_NULL_ARG == 1 && CAC_ERR_INVALID_ARG == 2 &&
          CAC_ERR_SIZE_MISMATCH == 3 && CAC_ERR_NONFINITE == 4 && CAC_ERR_BAD_STATE == 5 &&
          CAC_ERR_IO == 6 && CAC_ERR_FORMAT == 7 && CAC_ERR_BUFFER_TOO_SMALL == 8 &&
          CAC_ERR_NOMEM == 9 && CAC_ERR_INTERNAL == 10);
    for (i = 0; i < sizeof codes / sizeof codes[0]; ++i) {
        const char *s = cac_status_string((cac_status)codes[i]);
        CHECK(s != NULL && s[0] != '\0');
        for (j = 0; j < i; ++j)
            CHECK(s != NULL && strcmp(s, cac_status_string((cac_status)codes[j])) != 0);
    }
    CHECK(cac_status_string((cac_status)12345) != NULL);
    /* destroy(NULL) is a no-op. */
    cac_env_destroy(NULL);
    cac_agent_destroy(NULL);
    CHECK(1);
}

/* ---- environments ------------------------------------------------------------------- */

static void test_env_create_errors(void) {
    cac_env *env = ENV_SENTINEL;
    const char *bad_env_options[][2] = {
        {"force_mag=-1", "force_mag"},
        {"force_mag=0", "force_mag"},
        {"force_mag=abc", "force_mag"},
        {"bogus=1", "bogus"},
        {"max_steps=0", "max_steps"},
        {"max_steps=1.5", "max_steps"},
        {"gravity=nan", "gravity"},
        {"masscart=inf", "masscart"},
        {"max_steps=5;max_steps=5", "max_steps"},
        {"length", "length"},
    };
    size_t i;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "name", cac_env_create(NULL, NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_env_create("cartpole", NULL, 1, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "mountaincar", cac_env_create("mountaincar", NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "name", cac_env_create("", NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    for (i = 0; i < sizeof bad_env_options / sizeof bad_env_options[0]; ++i) {
        env = ENV_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad_env_options[i][1],
                   cac_env_create("cartpole", bad_env_options[i][0], 1, &env));
        if (env != ENV_SENTINEL) printf("    (env options \"%s\")\n", bad_env_options[i][0]);
        CHECK(env == ENV_SENTINEL);
    }
    /* Good ones. */
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", NULL, 1, &env));
    CHECK(env != NULL);
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "", 1, &env));
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "force_mag=5; max_steps = 20", 1, &env));
    cac_env_destroy(env);
}

static void test_env_calls(void) {
    cac_env *env = NULL;
    float obs[OBS], next_obs[OBS], action[ACT] = {0.5f};
    float big[OBS + 4];
    cac_step_info info;
    size_t od, ad, written, needed;
    char buf[4096];
    int steps, done;

    EXPECT_OK(cac_env_create("cartpole", "max_steps=500", 3, &env));
    if (!env) return;

    /* dims */
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_dims(NULL, &od, &ad));
    od = ad = 777;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs_dim", cac_env_dims(env, NULL, &ad));
    CHECK(ad == 777);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "act_dim", cac_env_dims(env, &od, NULL));
    CHECK(od == 777);
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == OBS && ad == ACT);

    /* step before reset */
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, ACT, next_obs, OBS, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));

    /* reset */
    fill_sentinel(obs, sizeof obs);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_reset(NULL, obs, OBS));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_env_reset(env, NULL, OBS));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, obs, OBS - 1));
    fill_sentinel(big, sizeof big);
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, big, OBS + 1));
    CHECK(is_sentinel(big, sizeof big));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, obs, 0));
    CHECK(is_sentinel(obs, sizeof obs));
    EXPECT_OK(cac_env_reset(env, obs, OBS));
    CHECK(!is_sentinel(obs, sizeof obs));

    /* step argument errors, each leaving the outputs and the episode alone */
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_step(NULL, action, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "action", cac_env_step(env, NULL, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "next_obs", cac_env_step(env, action, ACT, NULL, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "info", cac_env_step(env, action, ACT, next_obs, OBS, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_env_step(env, action, 0, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_env_step(env, action, ACT + 1, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_env_step(env, action, ACT, next_obs, OBS - 1, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_env_step(env, action, ACT, big, OBS + 1, &info));
    {
        float bad[ACT];
        bad[0] = (float)NAN;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
        bad[0] = (float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
        bad[0] = -(float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
    }
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));

    /* The rejected steps changed nothing: a twin environment that never saw them agrees bit
     * for bit. */
    {
        cac_env *twin = NULL;
        float tobs[OBS], tnext[OBS];
        cac_step_info tinfo;
        EXPECT_OK(cac_env_create("cartpole", "max_steps=500", 3, &twin));
        if (twin) {
            EXPECT_OK(cac_env_reset(twin, tobs, OBS));
            CHECK(memcmp(tobs, obs, sizeof obs) == 0);
            EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
            EXPECT_OK(cac_env_step(twin, action, ACT, tnext, OBS, &tinfo));
            CHECK(memcmp(tnext, next_obs, sizeof tnext) == 0);
            CHECK(memcmp(&tinfo, &info, sizeof info) == 0);
            cac_env_destroy(twin);
        }
    }
    CHECK(info.r1 > 0.0f && info.r1 <= 1.0f);
    CHECK(info.terminated == 0 && info.truncated == 0 && info.unsafe == 0 && info.collided == 0);

    /* describe */
    written = 777;
    memset(buf, 'Z', sizeof buf);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_describe(NULL, buf, sizeof buf, &written));
    CHECK(written == 777 && buf[0] == 'Z');
    needed = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_describe(env, NULL, 0, &needed));
    CHECK(needed > 1 && needed < sizeof buf);
    if (needed > 1 && needed < sizeof buf) {
        written = 12345;
        memset(buf, 'Z', sizeof buf);
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL,
                   cac_env_describe(env, buf, needed - 1, &written));
        CHECK(written == needed);
        CHECK(buf[0] == 'Z' && buf[needed - 2] == 'Z'); /* untouched */
        memset(buf, 'Z', sizeof buf);
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL, cac_env_describe(env, buf, 1, &written));
        CHECK(buf[0] == 'Z');
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL, cac_env_describe(env, buf, 1, NULL));
        written = 12345;
        EXPECT_OK(cac_env_describe(env, buf, needed, &written));
        CHECK(written == needed - 1);
        CHECK(buf[needed - 1] == '\0' && strlen(buf) == needed - 1);
        CHECK(buf[0] == '{' && buf[needed - 2] == '}');
        CHECK(strstr(buf, "cartpole") != NULL);
        EXPECT_OK(cac_env_describe(env, buf, sizeof buf, NULL));
        CHECK(strlen(buf) == needed - 1);
    }

    /* run until the episode ends, then step is BAD_STATE until the next reset */
    done = 0;
    action[0] = 1.0f;
    for (steps = 0; steps < 1000 && !done; ++steps) {
        cac_status s = cac_env_step(env, action, ACT, next_obs, OBS, &info);
        if (s != CAC_OK) break;
        done = info.terminated || info.truncated;
    }
    CHECK(done && info.terminated);
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, ACT, next_obs, OBS, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    EXPECT_OK(cac_env_reset(env, obs, OBS));
    EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
    cac_env_destroy(env);

    /* truncation by the time limit */
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "max_steps=3", 3, &env));
    if (env) {
        int k;
        action[0] = 0.0f;
        EXPECT_OK(cac_env_reset(env, obs, OBS));
        for (k = 0; k < 3; ++k) EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
        CHECK(info.truncated == 1 && info.terminated == 0);
        EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, ACT, next_obs, OBS, &info));
        cac_env_destroy(env);
    }
}

static void test_custom_env(void) {
    cac_env_callbacks cb = point_callbacks();
    point_env pe;
    cac_env *env = ENV_SENTINEL;
    float obs[1], next_obs[1], action[1] = {0.3f};
    cac_step_info info;
    char buf[512];
    size_t written;

    memset(&pe, 0, sizeof pe);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "callbacks", cac_env_create_custom(NULL, &pe, &env));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_env_create_custom(&cb, &pe, NULL));
    cb.reset = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "reset", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.step = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "step", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.obs_dim = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.act_dim = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "act_dim", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.n_barriers = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "n_barriers", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.max_episode_steps = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "max_episode_steps", cac_env_create_custom(&cb, &pe, &env));
    CHECK(env == ENV_SENTINEL);
    CHECK(pe.destroyed == 0); /* a failed create does not take ownership of `user` */

    /* destroy callback runs exactly once, at cac_env_destroy */
    cb = point_callbacks();
    env = NULL;
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &env));
    if (!env) return;
    cb.reset = NULL; /* the struct was copied */
    EXPECT_OK(cac_env_reset(env, obs, 1));
    EXPECT_OK(cac_env_step(env, action, 1, next_obs, 1, &info));
    EXPECT_OK(cac_env_describe(env, buf, sizeof buf, &written));
    CHECK(written == strlen(buf));
    CHECK(pe.destroyed == 0);
    cac_env_destroy(env);
    CHECK(pe.destroyed == 1);

    /* a failing reset callback: an error, not a crash, outputs untouched */
    memset(&pe, 0, sizeof pe);
    cb = point_callbacks();
    env = NULL;
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &env));
    if (!env) return;
    pe.fail_reset = 3;
    fill_sentinel(obs, sizeof obs);
    EXPECT_ERR(CAC_ERR_INTERNAL, "reset", cac_env_reset(env, obs, 1));
    CHECK(is_sentinel(obs, sizeof obs));
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, 1, next_obs, 1, &info));
    pe.fail_reset = 0;
    EXPECT_OK(cac_env_reset(env, obs, 1));

    /* a failing step callback */
    pe.fail_step_at = pe.steps + 1;
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_INTERNAL, "step", cac_env_step(env, action, 1, next_obs, 1, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    pe.fail_step_at = 0;
    /* the episode ended with the failure; the next call must be reset */
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, 1, next_obs, 1, &info));
    EXPECT_OK(cac_env_reset(env, obs, 1));
    EXPECT_OK(cac_env_step(env, action, 1, next_obs, 1, &info));

    /* a callback that writes NaN into the observation */
    pe.nan_step = 1;
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    {
        cac_status s = cac_env_step(env, action, 1, next_obs, 1, &info);
        CHECK(s != CAC_OK);
        CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    }
    pe.nan_step = 0;
    cac_env_destroy(env);
    CHECK(pe.destroyed == 1);
}

/* ---- agents ------------------------------------------------------------------------- */

static void test_agent_create_errors(void) {
    static const char *bad[][2] = {
        {"bogus=1", "bogus"},
        {"gamma=abc", "gamma"},
        {"gamma=1.5", "gamma"},
        {"gamma=1", "gamma"},
        {"gamma=0", "gamma"},
        {"gamma=-0.5", "gamma"},
        {"gamma=nan", "gamma"},
        {"gamma=inf", "gamma"},
        {"gamma=", "gamma"},
        {"gamma", "gamma"},
        {"gamma=0.9;gamma=0.9", "gamma"},
        {"tau=0", "tau"},
        {"tau=1.5", "tau"},
        {"batch=0", "batch"},
        {"batch=-3", "batch"},
        {"batch=8.5", "batch"},
        {"batch=65537", "batch"},
        {"batch=99999999999999999999999", "batch"},
        {"batch=16;buffer=8", "buffer"},
        {"buffer=0", "buffer"},
        {"warmup=-1", "warmup"},
        {"lr_actor=-1", "lr_actor"},
        {"lr_critic=x", "lr_critic"},
        {"alpha0=0", "alpha0"},
        {"alpha0=1", "alpha0"},
        {"beta0=1.5", "beta0"},
        {"restrict=cos:2", "restrict"},
        {"restrict=cos:1", "restrict"},
        {"restrict=cos:-0.1", "restrict"},
        {"restrict=cos:", "restrict"},
        {"restrict=dot:-1", "restrict"},
        {"restrict=dot:abc", "restrict"},
        {"restrict=foo", "restrict"},
        {"restrict=zero:1", "restrict"},
        {"restrict=", "restrict"},
        {"query_precision=double", "query_precision"},
        {"query_precision=", "query_precision"},
        {"reward=tradeoff:7", "reward"},
        {"reward=tradeoff:-0.1", "reward"},
        {"reward=tradeoff:", "reward"},
        {"reward=tradeoff:abc", "reward"},
        {"reward=sac", "reward"},
        {"critic_hidden=64,,64", "critic_hidden"},
        {"critic_hidden=", "critic_hidden"},
        {"critic_hidden=0", "critic_hidden"},
        {"critic_hidden=4097", "critic_hidden"},
        {"critic_hidden=64;critic_hidden=64", "critic_hidden"},
        {"actor_hidden=1,2,3,4,5,6,7,8,9", "actor_hidden"},
        {"actor_hidden=a,b", "actor_hidden"},
        {"actor_hidden=-4", "actor_hidden"},
        {"epsilon=2", "epsilon"},
        {"epsilon=-0.1", "epsilon"},
        {"backup_entropy=2", "backup_entropy"},
        {"timelimit_terminal=yes", "timelimit_terminal"},
        {"threads=0", "threads"},
        {"threads=65", "threads"},
        {"max_steps=0", "max_steps"},
        {"alpha_init=0", "alpha_init"},
        {"actor_hidden=16;Gamma=0.9", "Gamma"},
    };
    size_t i;
    cac_agent *a = AGENT_SENTINEL;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_agent_create(OBS, ACT, kSmallAgent, 1, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim", cac_agent_create(0, ACT, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "act_dim", cac_agent_create(OBS, 0, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim",
               cac_agent_create((size_t)-1, ACT, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        a = AGENT_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_agent_create(OBS, ACT, bad[i][0], 1, &a));
        if (a != AGENT_SENTINEL) {
            printf("    (agent options \"%s\" were accepted)\n", bad[i][0]);
            cac_agent_destroy(a);
            a = AGENT_SENTINEL;
        }
        CHECK(a == AGENT_SENTINEL);
    }

    /* LIBRARY BUG (suspected, see report): a trailing comma in a width list is malformed
     * ("64,64,") but accepted, because the list is split with getline, which drops the last
     * empty item. The correct behaviour is INVALID_ARG naming the key. */
    a = AGENT_SENTINEL;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "critic_hidden",
               cac_agent_create(OBS, ACT, "critic_hidden=64,64,", 1, &a));
    if (a != AGENT_SENTINEL) cac_agent_destroy(a);

    /* Accepted spellings */
    a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT, "actor_hidden=8; critic_hidden = 8,8 ;batch=4;buffer=4;",
                               1, &a));
    cac_agent_destroy(a);
    a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT,
                               "actor_hidden=8;critic_hidden=8;batch=4;buffer=8;restrict=cos:0.5;"
                               "gamma=0.95;epsilon=0;reward=cac",
                               1, &a));
    cac_agent_destroy(a);
}

static void test_agent_stage(void) {
    cac_agent *a = small_agent(1), *t = NULL;
    int stage = -99;
    if (!a) return;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_set_stage(NULL, 1));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_get_stage(NULL, &stage));
    CHECK(stage == -99);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "stage", cac_agent_get_stage(a, NULL));
    EXPECT_OK(cac_agent_get_stage(a, &stage));
    CHECK(stage == 1);
    /* out of range: not a stage at all (INVALID_ARG, "malformed or out-of-range value") */
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_agent_set_stage(a, 0));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_agent_set_stage(a, 3));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_agent_set_stage(a, -1));
    EXPECT_OK(cac_agent_get_stage(a, &stage));
    CHECK(stage == 1);
    EXPECT_OK(cac_agent_set_stage(a, 1));
    EXPECT_OK(cac_agent_set_stage(a, 2));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "stage", cac_agent_set_stage(a, 1));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_agent_set_stage(a, 3));
    EXPECT_OK(cac_agent_get_stage(a, &stage));
    CHECK(stage == 2);
    EXPECT_OK(cac_agent_set_stage(a, 2));
    cac_agent_destroy(a);

    EXPECT_OK(cac_agent_create(
        OBS, ACT, "actor_hidden=8;critic_hidden=8;batch=4;buffer=8;reward=tradeoff:0.5", 1, &t));
    if (!t) return;
    EXPECT_ERR(CAC_ERR_BAD_STATE, "stage", cac_agent_set_stage(t, 2));
    EXPECT_OK(cac_agent_get_stage(t, &stage));
    CHECK(stage == 1);
    EXPECT_OK(cac_agent_set_stage(t, 1));
    cac_agent_destroy(t);
}

static void test_agent_calls(void) {
    cac_agent *a = small_agent(2);
    float obs[OBS] = {0.1f, -0.2f, 0.03f, 0.0f}, action[ACT], big[ACT + 3];
    size_t od = 777, ad = 777;
    cac_train_stats st;
    if (!a) return;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_dims(NULL, &od, &ad));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs_dim", cac_agent_dims(a, NULL, &ad));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "act_dim", cac_agent_dims(a, &od, NULL));
    CHECK(od == 777 && ad == 777);
    EXPECT_OK(cac_agent_dims(a, &od, &ad));
    CHECK(od == OBS && ad == ACT);

    fill_sentinel(&st, sizeof st);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_stats(NULL, &st));
    CHECK(is_sentinel(&st, sizeof st));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_agent_stats(a, NULL));
    EXPECT_OK(cac_agent_stats(a, &st));
    CHECK(st.env_steps == 0 && st.gradient_steps == 0 && st.episodes == 0);

    fill_sentinel(action, sizeof action);
    fill_sentinel(big, sizeof big);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_act(NULL, obs, OBS, 1, action, ACT));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_agent_act(a, NULL, OBS, 1, action, ACT));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "action", cac_agent_act(a, obs, OBS, 1, NULL, ACT));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_agent_act(a, obs, OBS - 1, 1, action, ACT));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_agent_act(a, obs, 0, 1, action, ACT));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len", cac_agent_act(a, obs, OBS, 1, action, 0));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len", cac_agent_act(a, obs, OBS, 0, big, ACT + 1));
    CHECK(is_sentinel(big, sizeof big));
    {
        float bad[OBS];
        int k;
        for (k = 0; k < OBS; ++k) {
            memcpy(bad, obs, sizeof obs);
            bad[k] = (k % 2) ? (float)INFINITY : (float)NAN;
            EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_agent_act(a, bad, OBS, 1, action, ACT));
            EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_agent_act(a, bad, OBS, 0, action, ACT));
        }
    }
    CHECK(is_sentinel(action, sizeof action));
    EXPECT_OK(cac_agent_act(a, obs, OBS, 1, action, ACT));
    CHECK(action[0] >= -1.0f && action[0] <= 1.0f);

    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_update(NULL, 1));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "batch", cac_agent_update(a, 1));
    EXPECT_OK(cac_agent_update(a, 0)); /* nothing to do */
    EXPECT_OK(cac_agent_stats(a, &st));
    CHECK(st.gradient_steps == 0);
    cac_agent_destroy(a);
}

/* The stochastic act draws from the agent's generator; rejected calls must not. */
static void test_rejected_act_keeps_rng(void) {
    cac_agent *a = small_agent(11), *b = small_agent(11);
    float obs[OBS] = {0.2f, 0.1f, -0.05f, 0.3f}, bad[OBS], x[ACT], y[ACT];
    if (!a || !b) {
        cac_agent_destroy(a);
        cac_agent_destroy(b);
        return;
    }
    memcpy(bad, obs, sizeof obs);
    bad[2] = (float)NAN;
    EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_agent_act(a, bad, OBS, 0, x, ACT));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, NULL, cac_agent_act(a, obs, OBS, 0, x, 2));
    EXPECT_OK(cac_agent_act(a, obs, OBS, 0, x, ACT));
    EXPECT_OK(cac_agent_act(b, obs, OBS, 0, y, ACT));
    CHECK(memcmp(x, y, sizeof x) == 0);
    cac_agent_destroy(a);
    cac_agent_destroy(b);
}

static void test_observe(void) {
    cac_agent *a = small_agent(3);
    host_tr h;
    int i, field;
    char before[128], after[128];
    if (!a) return;
    tmp_name(before, sizeof before, "observe_before.cac");
    tmp_name(after, sizeof after, "observe_after.cac");

    make_transition(&h);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_observe(NULL, &h.t));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "transition", cac_agent_observe(a, NULL));
    h.t.obs = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_agent_observe(a, &h.t));
    h.t.obs = h.obs;
    h.t.action = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "action", cac_agent_observe(a, &h.t));
    h.t.action = h.action;
    h.t.next_obs = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "next_obs", cac_agent_observe(a, &h.t));
    h.t.next_obs = h.next_obs;
    h.t.barrier = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "barrier", cac_agent_observe(a, &h.t));
    h.t.barrier = h.barrier;
    h.t.next_barrier = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "next_barrier", cac_agent_observe(a, &h.t));
    h.t.next_barrier = h.next_barrier;
    h.t.n_barriers = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "n_barriers", cac_agent_observe(a, &h.t));
    h.t.n_barriers = NB;

    /* batch=8: seven good transitions are not enough */
    for (i = 0; i < 7; ++i) {
        make_transition(&h);
        EXPECT_OK(cac_agent_observe(a, &h.t));
    }
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_agent_update(a, 1));
    EXPECT_OK(cac_agent_save(a, before));

    /* n_barriers is fixed by the first transition */
    make_transition(&h);
    h.t.n_barriers = 1;
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "n_barriers", cac_agent_observe(a, &h.t));
    h.t.n_barriers = 3;
    {
        float b3[3] = {0.5f, 0.5f, 0.5f}, nb3[3] = {0.5f, 0.5f, 0.5f};
        h.t.barrier = b3;
        h.t.next_barrier = nb3;
        EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "n_barriers", cac_agent_observe(a, &h.t));
    }

    /* NaN, +Inf and -Inf in each field: rejected and not stored */
    for (field = 0; field < 7; ++field) {
        int kind;
        for (kind = 0; kind < 3; ++kind) {
            const float bad = kind == 0   ? (float)NAN
                              : kind == 1 ? (float)INFINITY
                                          : -(float)INFINITY;
            const char *name = NULL;
            make_transition(&h);
            switch (field) {
                case 0:
                    h.obs[OBS - 1] = bad;
                    name = "obs";
                    break;
                case 1:
                    h.action[0] = bad;
                    name = "action";
                    break;
                case 2:
                    h.next_obs[1] = bad;
                    name = "next_obs";
                    break;
                case 3:
                    h.barrier[1] = bad;
                    name = "barrier";
                    break;
                case 4:
                    h.next_barrier[0] = bad;
                    name = "next_barrier";
                    break;
                case 5:
                    h.t.lyapunov = bad;
                    name = "lyapunov";
                    break;
                default:
                    h.t.next_lyapunov = bad;
                    name = "next_lyapunov";
                    break;
            }
            EXPECT_ERR(CAC_ERR_NONFINITE, name, cac_agent_observe(a, &h.t));
        }
    }
    /* still seven stored transitions */
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_agent_update(a, 1));
    EXPECT_OK(cac_agent_save(a, after));
    CHECK(same_file_bytes(before, after));

    /* the eighth good one makes a batch */
    make_transition(&h);
    EXPECT_OK(cac_agent_observe(a, &h.t));
    EXPECT_OK(cac_agent_update(a, 2));
    {
        cac_train_stats st;
        EXPECT_OK(cac_agent_stats(a, &st));
        CHECK(st.gradient_steps == 2);
    }
    remove(before);
    remove(after);
    cac_agent_destroy(a);
}

static void test_queries(void) {
    cac_agent *a = small_agent(4);
    enum { N = 200 };
    static float obs[N * OBS], acts[N * ACT];
    static cac_safety out[N], one;
    cac_safety single, s2;
    int i;
    if (!a) return;
    for (i = 0; i < N * OBS; ++i) obs[i] = uniform_pm1();
    for (i = 0; i < N * ACT; ++i) acts[i] = uniform_pm1();

    fill_sentinel(&single, sizeof single);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_query_safety(NULL, obs, OBS, NULL, 0, &single));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_query_safety(a, NULL, OBS, NULL, 0, &single));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_query_safety(a, obs, OBS, NULL, 0, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_query_safety(a, obs, OBS - 1, NULL, 0, &single));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_query_safety(a, obs, OBS + 1, NULL, 0, &single));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len", cac_query_safety(a, obs, OBS, NULL, ACT, &single));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len", cac_query_safety(a, obs, OBS, acts, 0, &single));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_query_safety(a, obs, OBS, acts, ACT + 1, &single));
    {
        float bad_obs[OBS], bad_act[ACT];
        memcpy(bad_obs, obs, sizeof bad_obs);
        bad_obs[1] = (float)NAN;
        EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_query_safety(a, bad_obs, OBS, NULL, 0, &single));
        bad_obs[1] = -(float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_query_safety(a, bad_obs, OBS, acts, ACT, &single));
        bad_act[0] = (float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action",
                   cac_query_safety(a, obs, OBS, bad_act, ACT, &single));
        bad_act[0] = (float)NAN;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action",
                   cac_query_safety(a, obs, OBS, bad_act, ACT, &single));
    }
    CHECK(is_sentinel(&single, sizeof single));

    /* batch */
    fill_sentinel(out, sizeof out);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_query_safety_batch(NULL, N, obs, OBS, NULL, 0, out));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_query_safety_batch(a, N, NULL, OBS, NULL, 0, out));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_query_safety_batch(a, N, obs, OBS, NULL, 0, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "n", cac_query_safety_batch(a, 0, obs, OBS, NULL, 0, out));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_query_safety_batch(a, N, obs, 3, NULL, 0, out));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_query_safety_batch(a, N, obs, OBS, NULL, 1, out));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_query_safety_batch(a, N, obs, OBS, acts, 2, out));
    {
        float saved = obs[(N - 1) * OBS + 2];
        obs[(N - 1) * OBS + 2] = (float)NAN; /* last row only */
        EXPECT_ERR(CAC_ERR_NONFINITE, "obs", cac_query_safety_batch(a, N, obs, OBS, NULL, 0, out));
        obs[(N - 1) * OBS + 2] = saved;
        saved = acts[N - 1];
        acts[N - 1] = (float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action",
                   cac_query_safety_batch(a, N, obs, OBS, acts, ACT, out));
        acts[N - 1] = saved;
    }
    CHECK(is_sentinel(out, sizeof out));
    {
        /* n above the documented maximum of 4096 */
        float *many = (float *)calloc(4097 * OBS, sizeof(float));
        cac_safety *mo = (cac_safety *)malloc(4097 * sizeof(cac_safety));
        if (many && mo) {
            fill_sentinel(mo, 4097 * sizeof(cac_safety));
            EXPECT_ERR(CAC_ERR_INVALID_ARG, "n",
                       cac_query_safety_batch(a, 4097, many, OBS, NULL, 0, mo));
            CHECK(is_sentinel(mo, 4097 * sizeof(cac_safety)));
            EXPECT_OK(cac_query_safety_batch(a, 4096, many, OBS, NULL, 0, mo));
        }
        free(many);
        free(mo);
    }

    /* batch rows agree with single queries (V1 and Q1), across the internal chunking */
    EXPECT_OK(cac_query_safety_batch(a, N, obs, OBS, NULL, 0, out));
    {
        int agree = 1, exact = 1, sane = 1;
        for (i = 0; i < N; ++i) {
            EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, NULL, 0, &single));
            if (fabsf(single.value - out[i].value) > 1e-5f * (1.0f + fabsf(single.value)))
                agree = 0;
            if (!same_safety(&single, &out[i])) exact = 0;
            if (!(out[i].certificate >= 0.0f && out[i].certificate <= 1.0f)) sane = 0;
            if (out[i].certified != (out[i].certificate >= 1.0f - 0.05f)) sane = 0;
        }
        CHECK(agree);
        CHECK(sane);
        if (!exact)
            printf(
                "note: batch V1 rows are close to, but not bit-identical with, single queries\n");
    }
    EXPECT_OK(cac_query_safety_batch(a, N, obs, OBS, acts, ACT, out));
    {
        int agree = 1;
        for (i = 0; i < N; ++i) {
            EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, acts + i * ACT, ACT, &single));
            if (fabsf(single.value - out[i].value) > 1e-5f * (1.0f + fabsf(single.value)))
                agree = 0;
        }
        CHECK(agree);
    }
    /* queries are deterministic */
    EXPECT_OK(cac_query_safety(a, obs, OBS, NULL, 0, &one));
    EXPECT_OK(cac_query_safety(a, obs, OBS, NULL, 0, &s2));
    CHECK(same_safety(&one, &s2));
    cac_agent_destroy(a);
}

/* ---- train and evaluate --------------------------------------------------------------- */

typedef struct progress_state {
    int calls;
    int stop_after; /* 0: never stop */
    uint64_t last_env_steps;
} progress_state;

static int on_progress(void *user, const cac_train_stats *stats) {
    progress_state *p = (progress_state *)user;
    ++p->calls;
    p->last_env_steps = stats->env_steps;
    return p->stop_after > 0 && p->calls >= p->stop_after;
}

static void test_train_evaluate(void) {
    cac_agent *a = NULL, *cp = small_agent(5);
    cac_env *cart = NULL, *pt = NULL;
    cac_env_callbacks cb = point_callbacks();
    point_env pe;
    cac_eval_result ev;
    cac_train_stats st;
    progress_state ps;
    int stage;

    memset(&pe, 0, sizeof pe);
    EXPECT_OK(cac_agent_create(1, 1,
                               "actor_hidden=16;critic_hidden=16;batch=16;buffer=1000;warmup=20;"
                               "progress_every=50",
                               6, &a));
    EXPECT_OK(cac_env_create("cartpole", "max_steps=50", 9, &cart));
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &pt));
    if (!a || !cp || !cart || !pt) goto done;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_train(NULL, pt, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_train(a, NULL, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_train(a, pt, 0, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_train(a, pt, 3, 10, NULL, NULL));
    /* dims of agent (1/1) and cart-pole (4/1) differ */
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "env", cac_train(a, cart, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "env", cac_train(cp, pt, 1, 10, NULL, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "env", cac_train(a, cart, 2, 10, NULL, NULL));
    EXPECT_OK(cac_agent_get_stage(a, &stage));
    CHECK(stage == 1); /* the failed stage-2 call did not switch the stage */
    EXPECT_OK(cac_agent_stats(a, &st));
    CHECK(st.env_steps == 0 && st.gradient_steps == 0);
    CHECK(pe.resets == 0 && pe.steps == 0);

    fill_sentinel(&ev, sizeof ev);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_evaluate(NULL, pt, 1, &ev));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_evaluate(a, NULL, 1, &ev));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_evaluate(a, pt, 1, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "env", cac_evaluate(a, cart, 1, &ev));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "env", cac_evaluate(cp, pt, 1, &ev));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "episodes", cac_evaluate(a, pt, 0, &ev));
    CHECK(is_sentinel(&ev, sizeof ev));

    /* progress: every 50 steps and at the end */
    memset(&ps, 0, sizeof ps);
    EXPECT_OK(cac_train(a, pt, 1, 200, on_progress, &ps));
    CHECK(ps.calls == 4);
    CHECK(ps.last_env_steps == 200);
    /* a nonzero return stops after the current step, and cac_train returns CAC_OK */
    memset(&ps, 0, sizeof ps);
    ps.stop_after = 2;
    EXPECT_OK(cac_train(a, pt, 1, 100000, on_progress, &ps));
    CHECK(ps.calls == 2);
    EXPECT_OK(cac_agent_stats(a, &st));
    CHECK(st.env_steps == 300);
    CHECK(ps.last_env_steps == 300);
    CHECK(st.gradient_steps > 0);

    EXPECT_OK(cac_evaluate(a, pt, 2, &ev));
    CHECK(ev.episodes == 2);
    CHECK(ev.safe_rate >= 0.0 && ev.safe_rate <= 1.0);
    CHECK(ev.mean_initial_certificate >= 0.0 && ev.mean_initial_certificate <= 1.0);

    /* failing host callbacks during train and evaluate: errors, not crashes */
    pe.fail_reset = 5;
    EXPECT_ERR(CAC_ERR_INTERNAL, "reset", cac_train(a, pt, 1, 10, NULL, NULL));
    fill_sentinel(&ev, sizeof ev);
    EXPECT_ERR(CAC_ERR_INTERNAL, "reset", cac_evaluate(a, pt, 1, &ev));
    CHECK(is_sentinel(&ev, sizeof ev));
    pe.fail_reset = 0;
    pe.fail_step_at = pe.steps + 7;
    EXPECT_ERR(CAC_ERR_INTERNAL, "step", cac_train(a, pt, 1, 100, NULL, NULL));
    pe.fail_step_at = pe.steps + 3;
    EXPECT_ERR(CAC_ERR_INTERNAL, "step", cac_evaluate(a, pt, 1, &ev));
    CHECK(is_sentinel(&ev, sizeof ev));
    pe.fail_step_at = 0;
    /* and the agent and environment remain usable */
    EXPECT_OK(cac_train(a, pt, 1, 20, NULL, NULL));
    EXPECT_OK(cac_evaluate(a, pt, 1, &ev));

    /* stage 2, then stage 1 is refused by cac_train too */
    EXPECT_OK(cac_train(a, pt, 2, 20, NULL, NULL));
    EXPECT_ERR(CAC_ERR_BAD_STATE, "stage", cac_train(a, pt, 1, 20, NULL, NULL));
    EXPECT_OK(cac_agent_get_stage(a, &stage));
    CHECK(stage == 2);

    /* a trade-off agent has only stage 1 */
    {
        cac_agent *t = NULL;
        EXPECT_OK(cac_agent_create(1, 1,
                                   "actor_hidden=8;critic_hidden=8;batch=8;buffer=100;warmup=0;"
                                   "reward=tradeoff:0.3",
                                   1, &t));
        if (t) {
            EXPECT_ERR(CAC_ERR_BAD_STATE, "stage", cac_train(t, pt, 2, 20, NULL, NULL));
            EXPECT_OK(cac_agent_stats(t, &st));
            CHECK(st.env_steps == 0);
            EXPECT_OK(cac_train(t, pt, 1, 20, NULL, NULL));
            cac_agent_destroy(t);
        }
    }

done:
    cac_agent_destroy(a);
    cac_agent_destroy(cp);
    cac_env_destroy(cart);
    cac_env_destroy(pt);
    CHECK(pe.destroyed == 1);
}

/* ---- checkpoints ---------------------------------------------------------------------- */

enum { NQ = 12 };

static void query_all(const cac_agent *a, const float *obs, const float *acts, cac_safety *v,
                      cac_safety *q) {
    int i;
    for (i = 0; i < NQ; ++i) {
        EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, NULL, 0, &v[i]));
        EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, acts + i * ACT, ACT, &q[i]));
    }
}

static int all_same(const cac_safety *x, const cac_safety *y) {
    int i;
    for (i = 0; i < NQ; ++i)
        if (!same_safety(&x[i], &y[i])) return 0;
    return 1;
}

/* Loads `path` expecting `want`, with *out left at the sentinel. */
static void expect_load_fails_at(int line, const char *path, cac_status want, const char *what) {
    cac_agent *out = AGENT_SENTINEL;
    cac_status s = cac_agent_load(path, &out);
    char expr[200];
    snprintf(expr, sizeof expr, "cac_agent_load(%s)", what);
    check_status_at(line, expr, s, want, NULL);
    if (out != AGENT_SENTINEL) {
        ++g_failed;
        printf("FAIL line %d: %s changed *out\n", line, expr);
        if (s == CAC_OK) cac_agent_destroy(out);
    } else {
        ++g_passed;
    }
}
#define EXPECT_LOAD_FAILS(path, want, what) expect_load_fails_at(__LINE__, path, want, what)

static void test_checkpoints(void) {
    cac_agent *a = small_agent(8), *b = NULL;
    host_tr h;
    static float qobs[NQ * OBS], qact[NQ * ACT];
    cac_safety va[NQ], qa[NQ], vb[NQ], qb[NQ];
    char good[128], good2[128], bad[128], dir[128], base[128];
    unsigned char *bytes = NULL, *copy = NULL;
    size_t size = 0, len;
    int i;
    if (!a) return;

    tmp_name(good, sizeof good, "ckpt.cac");
    tmp_name(good2, sizeof good2, "ckpt2.cac");
    tmp_name(bad, sizeof bad, "bad.cac");
    tmp_name(dir, sizeof dir, "dir");
    for (i = 0; i < NQ * OBS; ++i) qobs[i] = uniform_pm1();
    for (i = 0; i < NQ * ACT; ++i) qact[i] = uniform_pm1();

    for (i = 0; i < 30; ++i) {
        make_transition(&h);
        EXPECT_OK(cac_agent_observe(a, &h.t));
    }
    EXPECT_OK(cac_agent_update(a, 5));

    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_save(NULL, good));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "path", cac_agent_save(a, NULL));
    EXPECT_OK(cac_agent_save(a, good));

    /* round trip: bit-identical answers */
    b = AGENT_SENTINEL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "path", cac_agent_load(NULL, &b));
    CHECK(b == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_agent_load(good, NULL));
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    CHECK(b != NULL && b != AGENT_SENTINEL);
    if (!b || b == AGENT_SENTINEL) goto done;
    query_all(a, qobs, qact, va, qa);
    query_all(b, qobs, qact, vb, qb);
    CHECK(all_same(va, vb));
    CHECK(all_same(qa, qb));
    {
        size_t od = 0, ad = 0;
        int sa = 0, sb = 0;
        float xa[ACT], xb[ACT];
        cac_train_stats ta, tb;
        EXPECT_OK(cac_agent_dims(b, &od, &ad));
        CHECK(od == OBS && ad == ACT);
        EXPECT_OK(cac_agent_get_stage(a, &sa));
        EXPECT_OK(cac_agent_get_stage(b, &sb));
        CHECK(sa == sb);
        for (i = 0; i < NQ; ++i) {
            EXPECT_OK(cac_agent_act(a, qobs + i * OBS, OBS, 1, xa, ACT));
            EXPECT_OK(cac_agent_act(b, qobs + i * OBS, OBS, 1, xb, ACT));
            CHECK(memcmp(xa, xb, sizeof xa) == 0);
        }
        EXPECT_OK(cac_agent_stats(a, &ta));
        EXPECT_OK(cac_agent_stats(b, &tb));
        CHECK(ta.env_steps == tb.env_steps && ta.gradient_steps == tb.gradient_steps &&
              ta.episodes == tb.episodes && ta.alpha == tb.alpha);
        CHECK(ta.gradient_steps == 5);
        /* saving the loaded agent gives the same file */
        EXPECT_OK(cac_agent_save(b, good2));
        CHECK(same_file_bytes(good, good2));
        /* training resumes bit-exactly (stochastic act and gradient steps) */
        EXPECT_OK(cac_agent_act(a, qobs, OBS, 0, xa, ACT));
        EXPECT_OK(cac_agent_act(b, qobs, OBS, 0, xb, ACT));
        CHECK(memcmp(xa, xb, sizeof xa) == 0);
        EXPECT_OK(cac_agent_update(a, 3));
        EXPECT_OK(cac_agent_update(b, 3));
        query_all(a, qobs, qact, va, qa);
        query_all(b, qobs, qact, vb, qb);
        CHECK(all_same(va, vb));
        CHECK(all_same(qa, qb));
        /* stage 2 survives a round trip */
        EXPECT_OK(cac_agent_set_stage(a, 2));
        EXPECT_OK(cac_agent_save(a, good2));
        cac_agent_destroy(b);
        b = NULL;
        EXPECT_OK(cac_agent_load(good2, &b));
        if (b) {
            EXPECT_OK(cac_agent_get_stage(b, &sb));
            CHECK(sb == 2);
            cac_agent_destroy(b);
            b = NULL;
        }
    }

    /* saving over an existing good checkpoint leaves no temporary file behind */
    EXPECT_OK(cac_agent_save(a, good));
    EXPECT_OK(cac_agent_save(a, good));
    snprintf(base, sizeof base, "%s", good);
    CHECK(count_entries_with_prefix(base, base) == 0);
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    cac_agent_destroy(b);
    b = NULL;

    /* unwritable paths */
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, "/nonexistent/dir/x.cac"));
    CHECK(mkdir(dir, 0755) == 0);
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, dir)); /* rename onto a directory */
    CHECK(count_entries_with_prefix(dir, dir) == 0);        /* its temporary file is gone */
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, ""));

    /* missing file, directory */
    EXPECT_LOAD_FAILS("/nonexistent/dir/x.cac", CAC_ERR_IO, "missing");
    {
        char missing[128];
        tmp_name(missing, sizeof missing, "does_not_exist.cac");
        EXPECT_LOAD_FAILS(missing, CAC_ERR_IO, "missing in cwd");
    }
    EXPECT_LOAD_FAILS(dir, CAC_ERR_IO, "directory");
    EXPECT_LOAD_FAILS("", CAC_ERR_IO, "empty path");

    bytes = read_bytes(good, &size);
    CHECK(bytes != NULL && size > 64);
    if (!bytes || size <= 64) goto done;
    copy = (unsigned char *)malloc(size + 16);
    if (!copy) goto done;

    /* truncations */
    {
        int ok_all = 1;
        size_t lens[4];
        for (len = 0; len <= 400 && len < size; ++len) {
            cac_agent *out = AGENT_SENTINEL;
            cac_status s;
            if (!write_bytes(bad, bytes, len)) {
                ok_all = 0;
                break;
            }
            s = cac_agent_load(bad, &out);
            if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                printf("FAIL truncated to %lu bytes: status %d (%s), *out %s\n", (unsigned long)len,
                       (int)s, cac_last_error(), out == AGENT_SENTINEL ? "unchanged" : "CHANGED");
                if (s == CAC_OK && out != AGENT_SENTINEL) cac_agent_destroy(out);
                ok_all = 0;
            }
        }
        CHECK(ok_all);
        lens[0] = size - 1;
        lens[1] = size - 4;
        lens[2] = size / 2;
        lens[3] = size - 5;
        for (i = 0; i < 4; ++i) {
            char what[64];
            snprintf(what, sizeof what, "truncated to %lu of %lu", (unsigned long)lens[i],
                     (unsigned long)size);
            CHECK(write_bytes(bad, bytes, lens[i]));
            EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, what);
        }
        /* trailing garbage */
        memcpy(copy, bytes, size);
        copy[size] = 0;
        CHECK(write_bytes(bad, copy, size + 1));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "one trailing byte");
    }

    /* one flipped byte (checksum not repaired) */
    {
        size_t positions[16];
        int np = 0, k;
        unsigned char masks[3] = {0x01, 0x80, 0xFF};
        positions[np++] = 0;
        positions[np++] = 7;
        positions[np++] = 8;  /* format version */
        positions[np++] = 12; /* kind */
        positions[np++] = 16; /* payload size */
        positions[np++] = 23;
        positions[np++] = 24; /* payload start */
        positions[np++] = 40;
        positions[np++] = size / 3;
        positions[np++] = size / 2;
        positions[np++] = size - 5;
        positions[np++] = size - 4; /* checksum */
        positions[np++] = size - 1;
        for (k = 0; k < np; ++k) {
            int m;
            for (m = 0; m < 3; ++m) {
                char what[64];
                memcpy(copy, bytes, size);
                copy[positions[k]] ^= masks[m];
                snprintf(what, sizeof what, "byte %lu ^ 0x%02x", (unsigned long)positions[k],
                         masks[m]);
                CHECK(write_bytes(bad, copy, size));
                EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, what);
            }
        }
        /* every 61st byte */
        {
            int ok_all = 1;
            size_t p;
            for (p = 0; p < size; p += 61) {
                cac_agent *out = AGENT_SENTINEL;
                cac_status s;
                memcpy(copy, bytes, size);
                copy[p] ^= 0x10;
                if (!write_bytes(bad, copy, size)) {
                    ok_all = 0;
                    break;
                }
                s = cac_agent_load(bad, &out);
                if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                    printf("FAIL flipped byte %lu: status %d (%s)\n", (unsigned long)p, (int)s,
                           cac_last_error());
                    if (s == CAC_OK && out != AGENT_SENTINEL) cac_agent_destroy(out);
                    ok_all = 0;
                }
            }
            CHECK(ok_all);
        }
    }

    /* a corrupted payload behind a repaired checksum: never a crash; FORMAT, or a loadable
     * agent that answers queries */
    {
        size_t p;
        int ok_all = 1;
        memcpy(copy, bytes, size);
        fix_crc(copy, size);
        CHECK(memcmp(copy, bytes, size) == 0); /* our CRC agrees with the file's */
        for (p = 0; p + 4 < size; ++p) {
            cac_agent *out = AGENT_SENTINEL;
            cac_status s;
            cac_safety sf;
            if (p > 400 && p % 13 != 0) continue; /* every byte of header, options and more */
            memcpy(copy, bytes, size);
            copy[p] ^= (unsigned char)(p % 2 ? 0x04 : 0x41);
            fix_crc(copy, size);
            if (!write_bytes(bad, copy, size)) {
                ok_all = 0;
                break;
            }
            s = cac_agent_load(bad, &out);
            if (s == CAC_OK && out != AGENT_SENTINEL && out != NULL) {
                cac_status q = cac_query_safety(out, qobs, OBS, NULL, 0, &sf);
                if (q != CAC_OK) {
                    printf("FAIL repaired-CRC flip at %lu loaded but query gave %d\n",
                           (unsigned long)p, (int)q);
                    ok_all = 0;
                }
                cac_agent_destroy(out);
            } else if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                printf("FAIL repaired-CRC flip at %lu: status %d (%s)\n", (unsigned long)p, (int)s,
                       cac_last_error());
                ok_all = 0;
            }
        }
        CHECK(ok_all);
        /* header fields behind a valid checksum */
        memcpy(copy, bytes, size);
        copy[8] = 4; /* version 4, newer than this library */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "format version 4");
        memcpy(copy, bytes, size);
        copy[12] = 9; /* another kind */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "kind 9");
        memcpy(copy, bytes, size);
        copy[12] = 2; /* a checkpoint's payload under the certificate file's kind */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "kind 2 with a checkpoint's payload");
        memcpy(copy, bytes, size);
        copy[16] ^= 0x01; /* payload size */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "payload size off by one");
    }

    /* foreign files */
    {
        const char *text = "This is not a checkpoint, just some text in a file.\n";
        unsigned char zeros[256];
        CHECK(write_bytes(bad, (const unsigned char *)text, strlen(text)));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "text file");
        memset(zeros, 0, sizeof zeros);
        CHECK(write_bytes(bad, zeros, sizeof zeros));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "zeros");
        CHECK(write_bytes(bad, bytes, 8)); /* magic only */
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "magic only");
        CHECK(write_bytes(bad, bytes, 28)); /* header and a checksum-sized tail */
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "header only");
    }

    /* the good file still loads after all that */
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    cac_agent_destroy(b);
    b = NULL;

done:
    free(bytes);
    free(copy);
    if (b != AGENT_SENTINEL) cac_agent_destroy(b);
    cac_agent_destroy(a);
    remove(good);
    remove(good2);
    remove(bad);
    rmdir(dir);
    CHECK(count_entries_with_prefix(g_prefix, NULL) == 0);
}

/* auv_pool through the public header: dimensions, options naming the key, describe's
 * buffer rules, refusal of non-finite actions, and that a collision ends the episode as
 * an unsafe, terminated step. */
static void test_auv_pool(void) {
    cac_env *env = ENV_SENTINEL;
    const char *bad[][2] = {
        {"obstacles=-1", "obstacles"},
        {"beams=0", "beams"},
        {"dt=0", "dt"},
        {"start_corner=4", "start_corner"},
        {"pool_half_size=abc", "pool_half_size"},
        {"start_offset=6", "start_offset"},
        {"max_range=-3", "max_range"},
        {"hull_width=nan", "hull_width"},
        {"force_mag=10", "force_mag"},
        {"goal_radius=0", "goal_radius"},
    };
    float obs[17], next_obs[17], action[1] = {0.0f}, nan_action[1];
    cac_step_info info;
    size_t od = 0, ad = 0, needed = 0, written = 0, i;
    char *buf = NULL;
    int steps = 0, obstacles = 0;
    const char *p;

    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        env = ENV_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_env_create("auv_pool", bad[i][0], 1, &env));
        CHECK(env == ENV_SENTINEL);
    }
    env = NULL;
    EXPECT_OK(cac_env_create("auv_pool", "beams=5", 1, &env));
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == 13 && ad == 1);
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("auv_pool", NULL, 2, &env));
    if (!env) return;
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == 17 && ad == 1);
    EXPECT_OK(cac_env_reset(env, obs, 17));

    /* describe: ask for the size, then exactly that capacity; one byte less fails. */
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_describe(env, NULL, 0, &needed));
    CHECK(needed > 100);
    buf = (char *)malloc(needed);
    if (!buf) return;
    fill_sentinel(buf, needed);
    written = 12345;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "needed",
               cac_env_describe(env, buf, needed - 1, &written));
    CHECK(is_sentinel(buf, needed) && written == needed);
    EXPECT_OK(cac_env_describe(env, buf, needed, &written));
    CHECK(written == needed - 1 && buf[written] == '\0' && strlen(buf) == written);
    CHECK(strstr(buf, "\"env\":\"auv_pool\"") != NULL && strstr(buf, "\"goal\"") != NULL);
    p = strstr(buf, "\"obstacles\":[");
    for (; p && (p = strstr(p, "\"length\":1,\"width\":1")) != NULL; ++p) ++obstacles;
    CHECK(obstacles == 9);

    /* A NaN action is refused and changes nothing. */
    nan_action[0] = NAN;
    fill_sentinel(next_obs, sizeof next_obs);
    EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, nan_action, 1, next_obs, 17, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs));

    /* Straight ahead from the corner: the vehicle ends at an obstacle, a wall or the goal. */
    do {
        EXPECT_OK(cac_env_step(env, action, 1, next_obs, 17, &info));
        ++steps;
    } while (!info.terminated && !info.truncated && steps < 3000);
    CHECK(info.terminated && steps < 2000);
    CHECK(info.collided ? (info.unsafe && info.barrier < 0 && !info.goal_reached)
                        : info.goal_reached);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, 1, next_obs, 17, &info));
    free(buf);
    cac_env_destroy(env);
}

/* cac_agent_set_options: only the per-step keys change; failures change nothing; the new
 * values are saved with the agent. */
static void test_set_options(void) {
    cac_agent *a = small_agent(21), *b = NULL;
    char before[128], after[128], again[128];
    const char *bad[][2] = {
        {"actor_hidden=8", "actor_hidden"},
        {"batch=4", "batch"},
        {"restrict=sideways", "restrict"},
        {"bogus=1", "bogus"},
        {"epsilon=2", "epsilon"},
        {"restrict=none;lr_actor=1", "lr_actor"},
        {"restrict", "restrict"},
        {"lr_actor_stage2_decay=-1", "lr_actor_stage2_decay"},
        {"query_precision=double", "query_precision"},
    };
    size_t i;
    if (!a) return;
    tmp_name(before, sizeof before, "opts_before.cac");
    tmp_name(after, sizeof after, "opts_after.cac");
    tmp_name(again, sizeof again, "opts_again.cac");
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_set_options(NULL, "restrict=none"));
    EXPECT_OK(cac_agent_save(a, before));
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i)
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_agent_set_options(a, bad[i][0]));
    EXPECT_OK(cac_agent_set_options(a, NULL));
    EXPECT_OK(cac_agent_set_options(a, ""));
    EXPECT_OK(cac_agent_save(a, after));
    CHECK(same_file_bytes(before, after));
    EXPECT_OK(cac_agent_set_options(a, "restrict=cos:0.2;epsilon=0.1;stage2_critic_warmup=5"));
    EXPECT_OK(cac_agent_save(a, after));
    CHECK(!same_file_bytes(before, after));
    EXPECT_OK(cac_agent_load(after, &b));
    if (b) {
        EXPECT_OK(cac_agent_save(b, again));
        CHECK(same_file_bytes(after, again));
        /* Setting the old values back gives the original bytes. */
        EXPECT_OK(cac_agent_set_options(b, "restrict=zero;epsilon=0.05;stage2_critic_warmup=0"));
        EXPECT_OK(cac_agent_save(b, again));
        CHECK(same_file_bytes(before, again));
    }
    remove(before);
    remove(after);
    remove(again);
    cac_agent_destroy(b);
    cac_agent_destroy(a);
}

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_abi_errors_%ld_", (long)getpid());
    test_library();
    test_env_create_errors();
    test_env_calls();
    test_custom_env();
    test_agent_create_errors();
    test_agent_stage();
    test_agent_calls();
    test_rejected_act_keeps_rng();
    test_observe();
    test_queries();
    test_train_evaluate();
    test_checkpoints();
    test_auv_pool();
    test_set_options();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
