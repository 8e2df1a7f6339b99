/* The safety queries of the C ABI: argument, size, non-finite and batch-limit errors leave the
 * outputs alone; batch rows agree with single queries for V1 and Q1 across the internal
 * chunking; certificates lie in [0, 1] and `certified` follows epsilon; queries are
 * deterministic. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "c_check.h"
#include "c_hosts.h"
#include "cac/cac.h"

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

int main(void) {
    test_queries();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
