/* cac_train and cac_evaluate through the C ABI: argument and dimension errors change neither
 * agent nor environment; progress callbacks come at the documented steps and a nonzero return
 * stops training; failing host callbacks are errors and leave both usable; the stage-2 gate
 * refuses an environment without state; stage 2 cannot go back to stage 1, and a trade-off
 * agent has no stage 2. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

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

/* ---- the stage-2 gate with a failing host environment ----------------------------------- */

static int point_get_state(void *user, double *state) {
    state[0] = ((point_env *)user)->x;
    return 0;
}

static int point_set_state(void *user, const double *state, float *obs, float *barrier,
                           float *lyapunov) {
    point_env *p = (point_env *)user;
    p->x = (float)state[0];
    obs[0] = p->x;
    barrier[0] = 1.0f - p->x * p->x;
    *lyapunov = p->x * p->x;
    return 0;
}

typedef struct gate_watch {
    cac_agent *agent;
    point_env *env;
    int reports;
    float accepted_action; /* the deterministic action at x = 0.3 after the first test */
} gate_watch;

static int fail_in_second_test(void *user, const cac_train_stats *stats) {
    gate_watch *w = (gate_watch *)user;
    const float x = 0.3f;
    (void)stats;
    if (++w->reports == 1) {
        cac_agent_act(w->agent, &x, 1, 1, &w->accepted_action, 1);
        /* ten training steps to the next test, then its second step fails */
        w->env->fail_step_at = w->env->steps + 12;
    }
    return 0;
}

/* A test that fails in the host's step ends the call with the error, on the accepted actor
 * and the training episode, both usable. */
static void test_gate_with_failing_env(void) {
    cac_agent *a = NULL;
    cac_env *pt = NULL;
    cac_env_callbacks cb = point_callbacks();
    cac_env_state_callbacks sc;
    point_env pe;
    gate_watch w;
    float obs, action, after;
    const float x = 0.3f;
    cac_step_info info;
    double state[13];
    size_t written = 0;
    memset(&pe, 0, sizeof pe);
    memset(&w, 0, sizeof w);
    sc.state_size = 1;
    sc.get_state = point_get_state;
    sc.set_state = point_set_state;
    EXPECT_OK(cac_agent_create(1, 1,
                               "actor_hidden=8;critic_hidden=8;batch=8;buffer=1000;warmup=10;"
                               "stage2_gate=4;stage2_gate_every=10;progress_every=10",
                               3, &a));
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &pt));
    if (!a || !pt) goto done;
    EXPECT_OK(cac_env_set_state_callbacks(pt, &sc));
    EXPECT_OK(cac_train(a, pt, 1, 30, NULL, NULL));
    w.agent = a;
    w.env = &pe;
    EXPECT_ERR(CAC_ERR_INTERNAL, "step", cac_train(a, pt, 2, 100, fail_in_second_test, &w));
    CHECK(w.reports == 1);
    EXPECT_OK(cac_agent_act(a, &x, 1, 1, &after, 1));
    CHECK(after == w.accepted_action);
    /* the training episode is back: running, and it steps */
    EXPECT_OK(cac_env_get_state(pt, state, 13, &written));
    CHECK(written == 13 && state[2] == 1.0);
    pe.fail_step_at = 0;
    action = 0.0f;
    EXPECT_OK(cac_env_step(pt, &action, 1, &obs, 1, &info));
done:
    cac_agent_destroy(a);
    cac_env_destroy(pt);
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

    /* the stage-2 gate needs an environment whose state it can restore: refused, naming the
     * key, before anything changes (a fresh agent's auto keys stay unresolved) */
    {
        cac_agent *g = NULL;
        char before[128], after[128];
        tmp_name(before, sizeof before, "gate_before.cac");
        tmp_name(after, sizeof after, "gate_after.cac");
        EXPECT_OK(cac_agent_create(1, 1, "actor_hidden=8;critic_hidden=8;stage2_gate=4", 1, &g));
        if (g) {
            EXPECT_OK(cac_agent_save(g, before));
            EXPECT_ERR(CAC_ERR_BAD_STATE, "stage2_gate", cac_train(g, pt, 2, 20, NULL, NULL));
            EXPECT_OK(cac_agent_save(g, after));
            CHECK(same_file_bytes(before, after));
            EXPECT_OK(cac_agent_set_options(g, "stage2_gate=auto")); /* a host env's: none */
            EXPECT_OK(cac_train(g, pt, 2, 20, NULL, NULL));
            cac_agent_destroy(g);
        }
        remove(before);
        remove(after);
    }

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
                                   "reward=tradeoff:0.3;stage2_gate=4",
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

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_training_%ld_", (long)getpid());
    test_train_evaluate();
    test_gate_with_failing_env();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
