/* cac_train_stats grows at its end: cac_agent_stats writes only the 0.1 fields, so an older
 * host's struct is never written past; cac_agent_stats_sized writes what fits in the size
 * given. The progress callback sees the call's elapsed time and steps. */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "cac/cac.h"

static int passed = 0, failed = 0;
#define CHECK(cond, what)                                 \
    do {                                                  \
        if (cond) {                                       \
            ++passed;                                     \
        } else {                                          \
            ++failed;                                     \
            printf("FAIL line %d: %s\n", __LINE__, what); \
        }                                                 \
    } while (0)

#define SIZE_01 (offsetof(cac_train_stats, refused_steps) + sizeof(uint64_t))

typedef struct seen {
    double last_elapsed;
    unsigned long long last_steps, total, calls, increasing;
} seen;

static int on_progress(void *user, const cac_train_stats *s) {
    seen *p = (seen *)user;
    p->increasing += s->call_steps > p->last_steps && s->elapsed_seconds >= p->last_elapsed;
    p->last_steps = s->call_steps;
    p->last_elapsed = s->elapsed_seconds;
    p->total = s->call_steps_total;
    ++p->calls;
    return 0;
}

int main(void) {
    unsigned char buf[sizeof(cac_train_stats) + 64];
    cac_agent *agent = NULL;
    cac_env *env = NULL;
    seen p;
    size_t i, intact;
    cac_train_stats full;
    memset(&p, 0, sizeof p);
    CHECK(cac_agent_create(4, 1,
                           "actor_hidden=8;critic_hidden=8;warmup=100;batch=32;"
                           "progress_every=250",
                           1, &agent) == CAC_OK,
          "create");
    CHECK(cac_env_create("cartpole", NULL, 1, &env) == CAC_OK, "env");
    CHECK(cac_train(agent, env, 1, 1000, on_progress, &p) == CAC_OK, "train");
    CHECK(p.calls == 4 && p.increasing == 4, "progress calls with growing steps and time");
    CHECK(p.total == 1000 && p.last_steps == 1000, "call_steps reaches call_steps_total");
    CHECK(p.last_elapsed > 0, "elapsed_seconds");

    memset(buf, 0xAB, sizeof buf);
    CHECK(cac_agent_stats(agent, (cac_train_stats *)(void *)buf) == CAC_OK, "stats");
    for (i = SIZE_01, intact = 1; i < sizeof buf; ++i) intact &= buf[i] == 0xAB;
    CHECK(intact, "cac_agent_stats wrote past the 0.1 struct");
    CHECK(((cac_train_stats *)(void *)buf)->env_steps == 1000, "env_steps through cac_agent_stats");

    memset(buf, 0xAB, sizeof buf);
    CHECK(cac_agent_stats_sized(agent, (cac_train_stats *)(void *)buf, SIZE_01 + 8) == CAC_OK,
          "sized");
    for (i = SIZE_01 + 8, intact = 1; i < sizeof buf; ++i) intact &= buf[i] == 0xAB;
    CHECK(intact, "cac_agent_stats_sized wrote past the size given");
    CHECK(cac_agent_stats_sized(agent, &full, sizeof full) == CAC_OK, "sized, whole struct");
    CHECK(full.env_steps == 1000 && full.gradient_steps > 0, "counters");
    CHECK(cac_agent_stats_sized(agent, &full, SIZE_01 - 1) == CAC_ERR_INVALID_ARG,
          "a size below the 0.1 struct is INVALID_ARG");
    CHECK(strstr(cac_last_error(), "size") != NULL, "the message names size");
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
