/* The agent calls of the C ABI with bad arguments, as a host program would make them: for each
 * failing call the status code, the message of cac_last_error() naming the argument, and that
 * the outputs and the agent are unchanged (a rejected act does not draw from the generator).
 * Stages: which switches are allowed, and a trade-off agent has only stage 1. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "c_check.h"
#include "c_hosts.h"
#include "cac/cac.h"

static void test_agent_create_arguments(void) {
    cac_agent *a = AGENT_SENTINEL;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_agent_create(OBS, ACT, kSmallAgent, 1, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim", cac_agent_create(0, ACT, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "act_dim", cac_agent_create(OBS, 0, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim",
               cac_agent_create((size_t)-1, ACT, kSmallAgent, 1, &a));
    CHECK(a == AGENT_SENTINEL);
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

int main(void) {
    test_agent_create_arguments();
    test_agent_stage();
    test_agent_calls();
    test_rejected_act_keeps_rng();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
