/* Which environment an agent was trained in, through the C ABI: cac_env_spec gives every
 * option of a built-in environment at its effective value (two options texts of the same
 * dynamics give one spec) and "custom" for a host's; cac_train and cac_certify record it in
 * the agent, checkpoints and certificate files keep it, and a file of format version 4 loads
 * with none. Both calls follow cac_env_describe's buffer rules. */
#define _POSIX_C_SOURCE 200809L

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

enum { CAP = 4096 };

static void spec_of(const char *name, const char *options, char *out) {
    cac_env *env = NULL;
    out[0] = 0;
    EXPECT_OK(cac_env_create(name, options, 3, &env));
    if (env) EXPECT_OK(cac_env_spec(env, out, CAP, NULL));
    cac_env_destroy(env);
}

static void trained_env_of(const cac_agent *a, char *out) {
    size_t n = 99;
    out[0] = 'x';
    EXPECT_OK(cac_agent_trained_env(a, out, CAP, &n));
    CHECK(n == strlen(out));
}

static void test_specs(void) {
    char a[CAP], b[CAP], c[CAP], small[8];
    size_t n = 0;
    cac_env *env = NULL;
    /* auv_pool's max_steps defaults to 2000 / action_repeat: the same dynamics either way. */
    spec_of("auv_pool", "action_repeat=2", a);
    spec_of("auv_pool", "max_steps=1000;action_repeat=2", b);
    CHECK(!strcmp(a, b));
    CHECK(!strncmp(a, "auv_pool:", 9) && strstr(a, ";action_repeat=2;") != NULL);
    spec_of("auv_pool", "", b);
    spec_of("auv_pool", "action_repeat=1", c);
    CHECK(!strcmp(b, c) && strcmp(a, b) != 0);
    CHECK(strstr(b, ";action_repeat=1;") != NULL && strstr(b, ";max_steps=2000;") != NULL);
    spec_of("cartpole", NULL, c);
    CHECK(!strncmp(c, "cartpole:", 9) && strstr(c, "max_steps=500") != NULL);
    /* The buffer rules: too small asks for the size with the NUL and leaves the buffer alone;
     * NULL asks too. */
    EXPECT_OK(cac_env_create("cartpole", NULL, 3, &env));
    memset(small, '#', sizeof small);
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_spec(env, small, sizeof small, &n));
    CHECK(n == strlen(c) + 1 && small[0] == '#' && small[7] == '#');
    n = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "needed", cac_env_spec(env, NULL, 0, &n));
    CHECK(n == strlen(c) + 1);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_spec(NULL, a, CAP, &n));
    cac_env_destroy(env);
}

static int host_reset(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    (void)user;
    (void)seed;
    memset(obs, 0, sizeof(float) * OBS);
    barrier[0] = 1;
    *lyapunov = 0;
    return 0;
}

static int host_step(void *user, const float *action, float *next_obs, float *barrier,
                     float *lyapunov, int *terminated, int *goal_reached) {
    (void)user;
    (void)action;
    memset(next_obs, 0, sizeof(float) * OBS);
    barrier[0] = 1;
    *lyapunov = 0;
    *terminated = 0;
    *goal_reached = 0;
    return 0;
}

static void test_custom_spec(void) {
    cac_env_callbacks cb;
    cac_env *env = NULL;
    char s[CAP];
    memset(&cb, 0, sizeof cb);
    cb.obs_dim = OBS;
    cb.act_dim = ACT;
    cb.n_barriers = 1;
    cb.max_episode_steps = 10;
    cb.reset = host_reset;
    cb.step = host_step;
    EXPECT_OK(cac_env_create_custom(&cb, NULL, &env));
    if (!env) return;
    EXPECT_OK(cac_env_spec(env, s, CAP, NULL));
    CHECK(!strcmp(s, "custom"));
    cac_env_destroy(env);
}

/* From inside cac_train: both calls read the held handles. */
typedef struct nested {
    const cac_agent *agent;
    const cac_env *env;
    int calls, ok;
} nested;

static int read_inside(void *user, const cac_train_stats *stats) {
    nested *n = (nested *)user;
    char a[CAP], e[CAP];
    (void)stats;
    ++n->calls;
    n->ok += cac_agent_trained_env(n->agent, a, CAP, NULL) == CAC_OK &&
             cac_env_spec(n->env, e, CAP, NULL) == CAC_OK && !strcmp(a, e);
    return 0;
}

static int stop_at_once(void *user, const cac_train_stats *stats) {
    (void)user;
    (void)stats;
    return 1;
}

/* Loads `path` expecting a FORMAT error whose message has `needle`. */
static void expect_format_error(const char *path, const char *needle) {
    cac_agent *b = NULL;
    EXPECT_ERR(CAC_ERR_FORMAT, needle, cac_agent_load(path, &b));
    CHECK(b == NULL);
    cac_agent_destroy(b);
}

/* The file image `file` (n bytes) of format version 5 as version 4 wrote it: without the
 * string at the payload's end. */
static size_t as_version4(unsigned char *file, size_t n, size_t spec_len) {
    const size_t cut = 8 + spec_len;
    uint64_t payload;
    memcpy(&payload, file + 16, sizeof payload);
    payload -= cut;
    memcpy(file + 16, &payload, sizeof payload);
    memmove(file + n - 4 - cut, file + n - 4, 4);
    n -= cut;
    file[8] = 4;
    fix_crc(file, n);
    return n;
}

/* The agent loaded from `path` names `spec` (empty: none). */
static void expect_file_names(const char *path, const char *spec) {
    cac_agent *b = NULL;
    char got[CAP];
    EXPECT_OK(cac_agent_load(path, &b));
    if (!b) return;
    trained_env_of(b, got);
    CHECK(!strcmp(got, spec));
    cac_agent_destroy(b);
}

/* `path` rewritten as format version 4 into `tmp` loads naming no environment. */
static void expect_version4_names_none(const char *path, const char *tmp, size_t spec_len) {
    size_t size = 0;
    unsigned char *bytes = read_bytes(path, &size);
    CHECK(bytes != NULL);
    if (!bytes) return;
    size = as_version4(bytes, size, spec_len);
    CHECK(write_bytes(tmp, bytes, size));
    expect_file_names(tmp, "");
    free(bytes);
}

static void test_recorded(void) {
    char spec2[CAP], spec1[CAP], got[CAP], ckpt[128], cert[128], old[128];
    cac_env *env = NULL, *other = NULL;
    cac_agent *a = NULL;
    size_t obs = 0, act = 0, size = 0, n = 0;
    unsigned char *bytes = NULL;
    tmp_name(ckpt, sizeof ckpt, "trained.cac");
    tmp_name(cert, sizeof cert, "trained_cert.cac");
    tmp_name(old, sizeof old, "trained_v4.cac");
    EXPECT_OK(cac_env_create("auv_pool", "action_repeat=2", 5, &env));
    EXPECT_OK(cac_env_create("auv_pool", NULL, 6, &other));
    if (!env || !other) goto done;
    EXPECT_OK(cac_env_spec(env, spec2, CAP, NULL));
    EXPECT_OK(cac_env_spec(other, spec1, CAP, NULL));
    EXPECT_OK(cac_env_dims(env, &obs, &act));
    EXPECT_OK(
        cac_agent_create(obs, act, "actor_hidden=16;critic_hidden=16;batch=8;warmup=20", 7, &a));
    if (!a) goto done;
    /* Never trained: nothing to say. */
    trained_env_of(a, got);
    CHECK(got[0] == 0);
    /* A refused call, or one of 0 steps, changes nothing. */
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "stage", cac_train(a, env, 3, 10, NULL, NULL));
    EXPECT_OK(cac_train(a, env, 1, 0, NULL, NULL));
    trained_env_of(a, got);
    CHECK(got[0] == 0);
    {
        nested n = {a, env, 0, 0};
        EXPECT_OK(cac_agent_set_options(a, "progress_every=20"));
        EXPECT_OK(cac_train(a, env, 1, 40, read_inside, &n));
        CHECK(n.calls >= 2 && n.ok == n.calls);
    }
    trained_env_of(a, got);
    CHECK(!strcmp(got, spec2));
    /* Buffer rules and arguments. */
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_agent_trained_env(a, got, 4, &n));
    CHECK(n == strlen(spec2) + 1);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_trained_env(NULL, got, CAP, &n));
    /* Checkpoints and certificate files keep it. */
    EXPECT_OK(cac_agent_save(a, ckpt));
    expect_file_names(ckpt, spec2);
    EXPECT_OK(cac_agent_export(a, cert));
    expect_file_names(cert, spec2);
    /* A hostile file: a NUL in the stored environment, or a length past the file. */
    bytes = read_bytes(cert, &size);
    CHECK(bytes != NULL && size > 4 + strlen(spec2));
    if (bytes) {
        unsigned char keep = bytes[size - 5];
        bytes[size - 5] = 0; /* the spec's last byte, before the CRC */
        fix_crc(bytes, size);
        CHECK(write_bytes(old, bytes, size));
        expect_format_error(old, "NUL");
        bytes[size - 5] = keep;
        {
            const uint64_t huge = 1ull << 40;
            memcpy(bytes + size - 4 - strlen(spec2) - 8, &huge, sizeof huge);
        }
        fix_crc(bytes, size);
        CHECK(write_bytes(old, bytes, size));
        expect_format_error(old, "string length");
        free(bytes);
        bytes = NULL;
    }
    /* Files of format version 4 have none: a checkpoint and a certificate. */
    expect_version4_names_none(ckpt, old, strlen(spec2));
    expect_version4_names_none(cert, old, strlen(spec2));
    /* Certification fits the critic in its environment: the agent then names that one, but
     * not after a call refused for too few samples or stopped before the fit. */
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "fewer than batch",
               cac_certify(a, other, 1, "starts=1", NULL, NULL));
    EXPECT_OK(cac_certify(a, other, 10000, NULL, stop_at_once, NULL));
    trained_env_of(a, got);
    CHECK(!strcmp(got, spec2));
    EXPECT_OK(cac_certify(a, other, 200, NULL, NULL, NULL));
    trained_env_of(a, got);
    CHECK(!strcmp(got, spec1));
done:
    free(bytes);
    cac_agent_destroy(a);
    cac_env_destroy(env);
    cac_env_destroy(other);
    remove(ckpt);
    remove(cert);
    remove(old);
}

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_trained_env_%ld_", (long)getpid());
    test_specs();
    test_custom_spec();
    test_recorded();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
