/* The helpers of examples/example_util.h that every program of examples/, experiments/ and
 * tools/ parses its arguments with: counts with k and M suffixes, real numbers, ranges, and
 * mkdir -p; and the warning of an agent trained in another environment.
 *
 *   test_example_util WORK_DIR      (the folders it makes stay there)
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../../examples/example_util.h"

static int failures = 0;

#define EXPECT(cond)                                                           \
    do {                                                                       \
        if (!(cond)) {                                                         \
            fprintf(stderr, "%s:%d: FAILED: %s\n", __FILE__, __LINE__, #cond); \
            ++failures;                                                        \
        }                                                                      \
    } while (0)

static int count(const char *text, unsigned long long *out) {
    return parse_count("test", "n", text, 0, ~0ULL, out);
}

/* Sends stderr to `log` until release_stderr, keeping the old one in *saved; 0 if it could
 * not. */
static int capture_stderr(const char *log, FILE **saved) {
    fflush(stderr);
    *saved = fdopen(dup(fileno(stderr)), "w");
    return freopen(log, "w", stderr) != NULL;
}

/* Puts stderr back and reads what went to `log` into text. */
static void release_stderr(FILE *saved, const char *log, char *text, size_t cap) {
    fflush(stderr);
    if (saved) {
        dup2(fileno(saved), fileno(stderr));
        fclose(saved);
    }
    text[0] = 0;
    FILE *f = fopen(log, "r");
    if (f) {
        text[fread(text, 1, cap - 1, f)] = 0;
        fclose(f);
    }
}

/* warn_other_env(agent, an auv_pool of `options`), its warning read back from `log`. */
static int warned(const cac_agent *agent, const char *name, const char *options, const char *log,
                  char *text, size_t cap) {
    cac_env *env = NULL;
    FILE *saved;
    int n = -1;
    text[0] = 0;
    if (cac_env_create(name, options, 1, &env) != CAC_OK) return -1;
    if (capture_stderr(log, &saved)) n = warn_other_env("test", agent, env);
    release_stderr(saved, log, text, cap);
    cac_env_destroy(env);
    return n;
}

static int is_dir(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

int main(int argc, char **argv) {
    unsigned long long v = 7;
    unsigned u = 7;
    double d = 7;
    char path[4096], file[4096];
    FILE *f;
    if (argc != 2) {
        fprintf(stderr, "usage: test_example_util WORK_DIR\n");
        return 2;
    }

    /* counts: digits, then at most one k or M */
    EXPECT(count("0", &v) && v == 0);
    EXPECT(count("10", &v) && v == 10);
    EXPECT(count("10k", &v) && v == 10000);
    EXPECT(count("2M", &v) && v == 2000000);
    EXPECT(count("18446744073709551615", &v) && v == 18446744073709551615ULL);
    v = 7;
    EXPECT(!count("", &v) && v == 7);
    EXPECT(!count("10x", &v) && v == 7);
    EXPECT(!count("1.5k", &v) && v == 7);
    EXPECT(!count("-3", &v) && v == 7);
    EXPECT(!count("+3", &v) && v == 7);
    EXPECT(!count(" 3", &v) && v == 7);
    EXPECT(!count("3 ", &v) && v == 7);
    EXPECT(!count("10kk", &v) && v == 7);
    EXPECT(!count("10K", &v) && v == 7);
    EXPECT(!count("k", &v) && v == 7);
    EXPECT(!count("1e6", &v) && v == 7);
    EXPECT(!count("18446744073709551616", &v) && v == 7); /* 2^64 */
    EXPECT(!count("18446744073709552k", &v) && v == 7);   /* overflows only with the suffix */
    /* ranges */
    EXPECT(parse_count("test", "n", "1k", 1, 1000, &v) && v == 1000);
    EXPECT(!parse_count("test", "n", "1001", 1, 1000, &v) && v == 1000);
    EXPECT(!parse_count("test", "n", "0", 1, 1000, &v) && v == 1000);
    EXPECT(parse_count_u("test", "n", "64", 64, 100, &u) && u == 64);
    EXPECT(parse_count_u("test", "n", "4M", 0, 4000000000u, &u) && u == 4000000);
    EXPECT(!parse_count_u("test", "n", "5M", 0, 100, &u) && u == 4000000);
    /* reals */
    EXPECT(parse_real("test", "x", "0.25", 0, 1, &d) && d == 0.25);
    EXPECT(parse_real("test", "x", "1e-3", 0, 1, &d) && d == 1e-3);
    EXPECT(!parse_real("test", "x", "2", 0, 1, &d) && d == 1e-3);
    EXPECT(!parse_real("test", "x", "0.5x", 0, 1, &d) && d == 1e-3);
    EXPECT(!parse_real("test", "x", "", 0, 1, &d) && d == 1e-3);
    EXPECT(!parse_real("test", "x", "nan", 0, 1, &d) && d == 1e-3);
    EXPECT(!parse_real("test", "x", "1e999", 0, 1, &d) && d == 1e-3);

    /* mkdir -p: nested, repeated, with a trailing and a doubled slash; a file in the way */
    snprintf(path, sizeof path, "%s/a/b//c/", argv[1]);
    EXPECT(make_dirs("test", path) == 0);
    snprintf(path, sizeof path, "%s/a/b/c", argv[1]);
    EXPECT(is_dir(path));
    EXPECT(make_dirs("test", path) == 0);
    snprintf(file, sizeof file, "%s/a/b/c/d/e/agent.cac", argv[1]);
    EXPECT(make_parent_dirs("test", file) == 0);
    snprintf(path, sizeof path, "%s/a/b/c/d/e", argv[1]);
    EXPECT(is_dir(path));
    EXPECT(make_parent_dirs("test", "agent.cac") == 0); /* the working folder */
    snprintf(file, sizeof file, "%s/a/plain", argv[1]);
    f = fopen(file, "w");
    EXPECT(f != NULL);
    if (f) fclose(f);
    snprintf(path, sizeof path, "%s/a/plain/sub", argv[1]);
    EXPECT(make_dirs("test", path) != 0);
    remove(file);

    /* warn_other_env: an agent trained with action_repeat=2 in front of the default pool. */
    {
        cac_env *env = NULL;
        cac_agent *agent = NULL;
        char text[4096];
        snprintf(file, sizeof file, "%s/warning.txt", argv[1]);
        EXPECT(cac_env_create("auv_pool", "action_repeat=2", 1, &env) == CAC_OK);
        EXPECT(cac_agent_create(17, 1, "actor_hidden=8;critic_hidden=8;batch=4;warmup=8", 1,
                                &agent) == CAC_OK);
        EXPECT(warned(agent, "auv_pool", NULL, file, text, sizeof text) == 0 && !text[0]);
        EXPECT(cac_train(agent, env, 1, 10, NULL, NULL) == CAC_OK);
        EXPECT(warned(agent, "auv_pool", "action_repeat=2", file, text, sizeof text) == 0 &&
               !text[0]);
        EXPECT(warned(agent, "auv_pool", NULL, file, text, sizeof text) == 2);
        EXPECT(strstr(text,
                      "test: warning: the agent was trained in action_repeat=2 (here 1), "
                      "max_steps=1000 (here 2000): its certificate speaks of that "
                      "environment\n") == text);
        EXPECT(warned(agent, "cartpole", NULL, file, text, sizeof text) == 1);
        EXPECT(strstr(text, "trained in auv_pool, not cartpole") != NULL);
        cac_agent_destroy(agent);
        cac_env_destroy(env);
        remove(file);
    }
    /* The lists' parts: keys are whole (b is not bb), a key only one side has is named. */
    {
        size_t n = 0;
        char text[512];
        const char *v = spec_value("bb=1;b=2;c=", "b", 1, &n);
        EXPECT(v && n == 1 && *v == '2');
        EXPECT(spec_value("bb=1;b=2;c=", "c", 1, &n) && n == 0);
        EXPECT(!spec_value("bb=1", "b", 1, &n) && !spec_value("", "b", 1, &n));
        snprintf(file, sizeof file, "%s/differences.txt", argv[1]);
        FILE *saved;
        int k = -1;
        if (capture_stderr(file, &saved)) {
            k = spec_differences("t", "a=1;b=2", "a=1;b=3;c=4", 1, 0);
            k = spec_differences("t", "a=1;b=3;c=4", "a=1;b=2", 0, k);
        }
        release_stderr(saved, file, text, sizeof text);
        EXPECT(k == 2 && !strcmp(text,
                                 "t: warning: the agent was trained in b=2 (here 3), "
                                 "no c (here 4)"));
        remove(file);
    }

    if (failures) {
        fprintf(stderr, "test_example_util: %d failures\n", failures);
        return 1;
    }
    printf("test_example_util: ok\n");
    return 0;
}
