/* The push loop of a host that owns its own environment: cac_agent_observe refuses missing,
 * mis-sized and non-finite fields of a transition without storing it (the checkpoint before
 * and after is byte-identical), and cac_agent_update trains once a batch is stored. */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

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

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_observe_%ld_", (long)getpid());
    test_observe();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
