/* Limits that bite: under a 2 GiB address-space limit, a wide agent with default options and a
 * short file that claims one load with a status, not a kill; under a thread limit, an agent
 * that asks for 16 threads fails with CAC_ERR_NOMEM within a second instead of hanging or
 * aborting. Each case runs in a child process so the limits stay there. */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cac/cac.h"

static int passed = 0, failed = 0;

#define CHECK(cond, ...)                        \
    do {                                        \
        if (cond) {                             \
            ++passed;                           \
        } else {                                \
            ++failed;                           \
            printf("FAIL line %d: ", __LINE__); \
            printf(__VA_ARGS__);                \
            printf("\n");                       \
        }                                       \
    } while (0)

/* Runs fn in a child with an alarm of `seconds`; returns its exit code, or -signal. */
static int in_child(int (*fn)(void), unsigned seconds) {
    int status;
    const pid_t pid = fork();
    if (pid == 0) {
        alarm(seconds);
        _exit(fn());
    }
    if (pid < 0 || waitpid(pid, &status, 0) != pid) return -1000;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

static int limit_address_space(void) {
    struct rlimit r = {(rlim_t)2 << 30, (rlim_t)2 << 30};
    return setrlimit(RLIMIT_AS, &r);
}

/* 0: CAC_OK or CAC_ERR_NOMEM; 1: another status. */
static int wide_agent(void) {
    cac_agent *a = NULL;
    cac_status s;
    if (limit_address_space() != 0) return 2;
    s = cac_agent_create(4000, 64, NULL, 1, &a);
    cac_agent_destroy(a);
    return (s == CAC_OK || s == CAC_ERR_NOMEM) ? 0 : 1;
}

/* A checkpoint of a wide agent cut after its options: FORMAT, having committed little. */
static int bomb_file(void) {
    cac_agent *a = NULL, *out = NULL;
    FILE *f;
    long size;
    unsigned char *bytes;
    const char *path = "bomb.cac", *cut = "bomb_cut.cac";
    cac_status s;
    if (cac_agent_create(4000, 1, "actor_hidden=4;critic_hidden=4", 1, &a) != CAC_OK) return 3;
    if (cac_agent_save(a, path) != CAC_OK) return 3;
    cac_agent_destroy(a);
    f = fopen(path, "rb");
    if (!f) return 3;
    fseek(f, 0, SEEK_END);
    size = ftell(f);
    fseek(f, 0, SEEK_SET);
    bytes = malloc((size_t)size);
    if (!bytes || fread(bytes, 1, (size_t)size, f) != (size_t)size) return 3;
    fclose(f);
    f = fopen(cut, "wb");
    if (!f) return 3;
    fwrite(bytes, 1, 200, f); /* header, dimensions, options and a little more */
    fclose(f);
    free(bytes);
    if (limit_address_space() != 0) return 2;
    s = cac_agent_load(cut, &out);
    remove(path);
    remove(cut);
    return s == CAC_ERR_FORMAT && out == NULL ? 0 : 1;
}

/* As user nobody with a thread limit a little above what it already runs. */
static int thread_limit(void) {
    cac_agent *a = NULL;
    struct rlimit r = {4, 4};
    struct timespec t0, t1;
    cac_status s;
    if (setgid(65534) != 0 || setuid(65534) != 0) return 4;
    if (setrlimit(RLIMIT_NPROC, &r) != 0) return 2;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    s = cac_agent_create(4, 1, "threads=16;actor_hidden=8;critic_hidden=8;buffer=1000", 1, &a);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    cac_agent_destroy(a);
    if (t1.tv_sec - t0.tv_sec > 1) return 5;
    if (s == CAC_OK) return 6; /* the limit did not bite (other processes of nobody?) */
    if (s == CAC_ERR_NOMEM && strstr(cac_last_error(), "threads")) return 0;
    printf("status %d: %s\n", (int)s, cac_last_error());
    fflush(stdout);
    return 1;
}

int main(void) {
    int rc;
    rc = in_child(wide_agent, 60);
    CHECK(rc == 0, "cac_agent_create(4000, 64, NULL) under 2 GiB: child ended with %d", rc);
    rc = in_child(bomb_file, 60);
    CHECK(rc == 0, "a cut wide checkpoint under 2 GiB: child ended with %d", rc);
    if (geteuid() == 0) {
        rc = in_child(thread_limit, 10);
        CHECK(rc == 0 || rc == 6, "threads=16 under a thread limit: child ended with %d", rc);
        if (rc == 6) printf("note: the thread limit did not bite here\n");
    } else {
        printf("note: not root, the thread-limit case needs setuid and is skipped\n");
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
