/* A safety query, a batch query and cac_shield at the largest layer widths run on a thread
 * whose stack is exactly CAC_QUERY_STACK_BYTES (the header's promise), and answer as on the
 * main thread. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "cac/cac.h"

typedef struct job {
    const cac_agent *agent;
    float obs[64], action;
    cac_safety v, q, batch[8];
    float shielded;
    int ok;
} job;

static void *run(void *arg) {
    job *j = (job *)arg;
    float rows[8 * 64];
    cac_shield_info info;
    int i;
    for (i = 0; i < 8 * 64; ++i) rows[i] = j->obs[i % 64];
    j->ok = cac_query_safety(j->agent, j->obs, 64, NULL, 0, &j->v) == CAC_OK &&
            cac_query_safety(j->agent, j->obs, 64, &j->action, 1, &j->q) == CAC_OK &&
            cac_query_safety_batch(j->agent, 8, rows, 64, NULL, 0, j->batch) == CAC_OK &&
            cac_shield(j->agent, j->obs, 64, &j->action, 1, &j->shielded, &info) == CAC_OK;
    return NULL;
}

int main(void) {
    cac_agent *agent = NULL;
    pthread_attr_t attr;
    pthread_t thread;
    job small, main_thread;
    int i, failed = 0;
    /* Widths at CAC_MAX_HIDDEN_WIDTH: the queries' scratch is sized for them. */
    if (cac_agent_create(64, 1, "actor_hidden=4096;critic_hidden=4096,16;buffer=300", 1, &agent) !=
        CAC_OK) {
        printf("create: %s\n0 passed, 1 failed\n", cac_last_error());
        return 1;
    }
    memset(&small, 0, sizeof small);
    for (i = 0; i < 64; ++i) small.obs[i] = 0.01f * (float)i;
    small.action = 0.7f;
    small.agent = agent;
    main_thread = small;
    run(&main_thread);
    pthread_attr_init(&attr);
    if (pthread_attr_setstacksize(&attr, CAC_QUERY_STACK_BYTES) != 0 ||
        pthread_create(&thread, &attr, run, &small) != 0) {
        printf("no thread with a %d-byte stack\n0 passed, 1 failed\n", CAC_QUERY_STACK_BYTES);
        return 1;
    }
    pthread_join(thread, NULL);
    if (!small.ok || !main_thread.ok) ++failed;
    if (small.v.value != main_thread.v.value || small.q.value != main_thread.q.value ||
        small.shielded != main_thread.shielded)
        ++failed;
    printf("queries on a %d-byte stack: %s\n", CAC_QUERY_STACK_BYTES, failed ? "FAIL" : "ok");
    printf("%d passed, %d failed\n", failed ? 0 : 1, failed);
    cac_agent_destroy(agent);
    return failed;
}
