/* Option texts through the C ABI: every malformed, out-of-range, unknown or repeated key is
 * INVALID_ARG with a message naming the key and no agent made; the accepted spellings (spaces,
 * a trailing separator) work. cac_agent_set_options changes only the per-step keys, a failure
 * changes nothing, and the new values are saved with the agent and load back. */
#define _POSIX_C_SOURCE 200809L

#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

static void test_agent_create_options(void) {
    static const char *bad[][2] = {
        {"bogus=1", "bogus"},
        {"gamma=abc", "gamma"},
        {"gamma=1.5", "gamma"},
        {"gamma=1", "gamma"},
        {"gamma=0", "gamma"},
        {"gamma=-0.5", "gamma"},
        {"gamma=nan", "gamma"},
        {"gamma=inf", "gamma"},
        {"gamma=", "gamma"},
        {"gamma", "gamma"},
        {"gamma=0.9;gamma=0.9", "gamma"},
        {"tau=0", "tau"},
        {"tau=1.5", "tau"},
        {"batch=0", "batch"},
        {"batch=-3", "batch"},
        {"batch=8.5", "batch"},
        {"batch=65537", "batch"},
        {"batch=99999999999999999999999", "batch"},
        {"batch=16;buffer=8", "buffer"},
        {"buffer=0", "buffer"},
        {"warmup=-1", "warmup"},
        {"lr_actor=-1", "lr_actor"},
        {"lr_critic=x", "lr_critic"},
        {"alpha0=0", "alpha0"},
        {"alpha0=1", "alpha0"},
        {"beta0=1.5", "beta0"},
        {"restrict=cos:2", "restrict"},
        {"restrict=cos:1", "restrict"},
        {"restrict=cos:-0.1", "restrict"},
        {"restrict=cos:", "restrict"},
        {"restrict=dot:-1", "restrict"},
        {"restrict=dot:abc", "restrict"},
        {"restrict=foo", "restrict"},
        {"restrict=zero:1", "restrict"},
        {"restrict=", "restrict"},
        {"query_precision=double", "query_precision"},
        {"query_precision=", "query_precision"},
        {"reward=tradeoff:7", "reward"},
        {"reward=tradeoff:-0.1", "reward"},
        {"reward=tradeoff:", "reward"},
        {"reward=tradeoff:abc", "reward"},
        {"reward=sac", "reward"},
        {"critic_hidden=64,,64", "critic_hidden"},
        {"critic_hidden=", "critic_hidden"},
        {"critic_hidden=0", "critic_hidden"},
        {"critic_hidden=4097", "critic_hidden"},
        {"critic_hidden=64;critic_hidden=64", "critic_hidden"},
        {"actor_hidden=1,2,3,4,5,6,7,8,9", "actor_hidden"},
        {"actor_hidden=a,b", "actor_hidden"},
        {"actor_hidden=-4", "actor_hidden"},
        {"epsilon=2", "epsilon"},
        {"epsilon=-0.1", "epsilon"},
        {"backup_entropy=2", "backup_entropy"},
        {"timelimit_terminal=yes", "timelimit_terminal"},
        {"threads=0", "threads"},
        {"threads=65", "threads"},
        {"max_steps=0", "max_steps"},
        {"alpha_init=0", "alpha_init"},
        {"actor_hidden=16;Gamma=0.9", "Gamma"},
    };
    size_t i;
    cac_agent *a = AGENT_SENTINEL;

    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        a = AGENT_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_agent_create(OBS, ACT, bad[i][0], 1, &a));
        if (a != AGENT_SENTINEL) {
            printf("    (agent options \"%s\" were accepted)\n", bad[i][0]);
            cac_agent_destroy(a);
            a = AGENT_SENTINEL;
        }
        CHECK(a == AGENT_SENTINEL);
    }

    /* A trailing comma in a width list ("64,64,") is malformed too; a split with getline
     * would drop the empty last item and accept it. */
    a = AGENT_SENTINEL;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "critic_hidden",
               cac_agent_create(OBS, ACT, "critic_hidden=64,64,", 1, &a));
    if (a != AGENT_SENTINEL) cac_agent_destroy(a);

    /* Accepted spellings */
    a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT, "actor_hidden=8; critic_hidden = 8,8 ;batch=4;buffer=4;",
                               1, &a));
    cac_agent_destroy(a);
    a = NULL;
    EXPECT_OK(cac_agent_create(OBS, ACT,
                               "actor_hidden=8;critic_hidden=8;batch=4;buffer=8;restrict=cos:0.5;"
                               "gamma=0.95;epsilon=0;reward=cac",
                               1, &a));
    cac_agent_destroy(a);
}

/* cac_agent_set_options: only the per-step keys change; failures change nothing; the new
 * values are saved with the agent. */
static void test_set_options(void) {
    cac_agent *a = small_agent(21), *b = NULL;
    char before[128], after[128], again[128];
    const char *bad[][2] = {
        {"actor_hidden=8", "actor_hidden"},
        {"batch=4", "batch"},
        {"restrict=sideways", "restrict"},
        {"bogus=1", "bogus"},
        {"epsilon=2", "epsilon"},
        {"restrict=none;lr_actor=1", "lr_actor"},
        {"restrict", "restrict"},
        {"lr_actor_stage2_decay=-1", "lr_actor_stage2_decay"},
        {"query_precision=double", "query_precision"},
    };
    size_t i;
    if (!a) return;
    tmp_name(before, sizeof before, "opts_before.cac");
    tmp_name(after, sizeof after, "opts_after.cac");
    tmp_name(again, sizeof again, "opts_again.cac");
    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_set_options(NULL, "restrict=none"));
    EXPECT_OK(cac_agent_save(a, before));
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i)
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_agent_set_options(a, bad[i][0]));
    EXPECT_OK(cac_agent_set_options(a, NULL));
    EXPECT_OK(cac_agent_set_options(a, ""));
    EXPECT_OK(cac_agent_save(a, after));
    CHECK(same_file_bytes(before, after));
    EXPECT_OK(cac_agent_set_options(a, "restrict=cos:0.2;epsilon=0.1;stage2_critic_warmup=5"));
    EXPECT_OK(cac_agent_save(a, after));
    CHECK(!same_file_bytes(before, after));
    EXPECT_OK(cac_agent_load(after, &b));
    if (b) {
        EXPECT_OK(cac_agent_save(b, again));
        CHECK(same_file_bytes(after, again));
        /* Setting the old values back gives the original bytes. */
        EXPECT_OK(cac_agent_set_options(b, "restrict=zero;epsilon=0.05;stage2_critic_warmup=0"));
        EXPECT_OK(cac_agent_save(b, again));
        CHECK(same_file_bytes(before, again));
    }
    remove(before);
    remove(after);
    remove(again);
    cac_agent_destroy(b);
    cac_agent_destroy(a);
}

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_options_%ld_", (long)getpid());
    test_agent_create_options();
    test_set_options();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
