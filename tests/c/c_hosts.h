/* What the plain C tests feed the library: deterministic host-side numbers, a host-defined
 * environment (a 1-D point that must stay in [-1, 1], with switches that make its callbacks
 * fail), transitions a host pushes (cart-pole sized), and a small agent that trains fast. */
#ifndef CAC_TESTS_C_HOSTS_H
#define CAC_TESTS_C_HOSTS_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "c_check.h"

/* ---- deterministic host-side numbers ---------------------------------------------------- */

static uint64_t g_lcg = 0x9E3779B97F4A7C15u;
static inline float uniform_pm1(void) {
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

static inline int point_reset(void *user, uint64_t seed, float *obs, float *barrier,
                              float *lyapunov) {
    point_env *p = (point_env *)user;
    ++p->resets;
    if (p->fail_reset) return p->fail_reset;
    p->x = (float)((double)(seed % 1000u) / 1000.0 - 0.5);
    obs[0] = p->x;
    barrier[0] = 1.0f - p->x * p->x;
    *lyapunov = p->x * p->x;
    return 0;
}

static inline int point_step(void *user, const float *action, float *next_obs, float *barrier,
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

static inline void point_destroy(void *user) {
    ++((point_env *)user)->destroyed;
}

static inline cac_env_callbacks point_callbacks(void) {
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

static inline void make_transition(host_tr *h) {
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

static inline cac_agent *small_agent(uint64_t seed) {
    cac_agent *a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT, kSmallAgent, seed, &a));
    return a;
}

static inline int same_safety(const cac_safety *a, const cac_safety *b) {
    return memcmp(&a->value, &b->value, sizeof(float)) == 0 &&
           memcmp(&a->certificate, &b->certificate, sizeof(float)) == 0 &&
           a->certified == b->certified;
}

#endif
