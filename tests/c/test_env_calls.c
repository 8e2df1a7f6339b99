/* The environment calls of the C ABI, as a host program makes them: creation errors name the
 * option or argument at fault and make nothing; reset, step and describe refuse bad arguments
 * and leave outputs and the episode alone (a twin that never saw the rejected calls agrees bit
 * for bit); episodes end by termination and by the time limit. Host-defined environments:
 * callback checks, ownership of `user`, and failing or NaN-writing callbacks as errors.
 * auv_pool: dimensions, options, describe's buffer rules and a collision ending an episode. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "c_check.h"
#include "c_hosts.h"
#include "cac/cac.h"

static void test_env_create_errors(void) {
    cac_env *env = ENV_SENTINEL;
    const char *bad_env_options[][2] = {
        {"force_mag=-1", "force_mag"},
        {"force_mag=0", "force_mag"},
        {"force_mag=abc", "force_mag"},
        {"bogus=1", "bogus"},
        {"max_steps=0", "max_steps"},
        {"max_steps=1.5", "max_steps"},
        {"gravity=nan", "gravity"},
        {"masscart=inf", "masscart"},
        {"max_steps=5;max_steps=5", "max_steps"},
        {"length", "length"},
    };
    size_t i;

    EXPECT_ERR(CAC_ERR_NULL_ARG, "name", cac_env_create(NULL, NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_env_create("cartpole", NULL, 1, NULL));
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "mountaincar", cac_env_create("mountaincar", NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "name", cac_env_create("", NULL, 1, &env));
    CHECK(env == ENV_SENTINEL);
    for (i = 0; i < sizeof bad_env_options / sizeof bad_env_options[0]; ++i) {
        env = ENV_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad_env_options[i][1],
                   cac_env_create("cartpole", bad_env_options[i][0], 1, &env));
        if (env != ENV_SENTINEL) printf("    (env options \"%s\")\n", bad_env_options[i][0]);
        CHECK(env == ENV_SENTINEL);
    }
    /* Good ones. */
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", NULL, 1, &env));
    CHECK(env != NULL);
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "", 1, &env));
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "force_mag=5; max_steps = 20", 1, &env));
    cac_env_destroy(env);
}

static void test_env_calls(void) {
    cac_env *env = NULL;
    float obs[OBS], next_obs[OBS], action[ACT] = {0.5f};
    float big[OBS + 4];
    cac_step_info info;
    size_t od, ad, written, needed;
    char buf[4096];
    int steps, done;

    EXPECT_OK(cac_env_create("cartpole", "max_steps=500", 3, &env));
    if (!env) return;

    /* dims */
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_dims(NULL, &od, &ad));
    od = ad = 777;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs_dim", cac_env_dims(env, NULL, &ad));
    CHECK(ad == 777);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "act_dim", cac_env_dims(env, &od, NULL));
    CHECK(od == 777);
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == OBS && ad == ACT);

    /* step before reset */
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, ACT, next_obs, OBS, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));

    /* reset */
    fill_sentinel(obs, sizeof obs);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_reset(NULL, obs, OBS));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "obs", cac_env_reset(env, NULL, OBS));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, obs, OBS - 1));
    fill_sentinel(big, sizeof big);
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, big, OBS + 1));
    CHECK(is_sentinel(big, sizeof big));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len", cac_env_reset(env, obs, 0));
    CHECK(is_sentinel(obs, sizeof obs));
    EXPECT_OK(cac_env_reset(env, obs, OBS));
    CHECK(!is_sentinel(obs, sizeof obs));

    /* step argument errors, each leaving the outputs and the episode alone */
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_step(NULL, action, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "action", cac_env_step(env, NULL, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "next_obs", cac_env_step(env, action, ACT, NULL, OBS, &info));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "info", cac_env_step(env, action, ACT, next_obs, OBS, NULL));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_env_step(env, action, 0, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "act_len",
               cac_env_step(env, action, ACT + 1, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_env_step(env, action, ACT, next_obs, OBS - 1, &info));
    EXPECT_ERR(CAC_ERR_SIZE_MISMATCH, "obs_len",
               cac_env_step(env, action, ACT, big, OBS + 1, &info));
    {
        float bad[ACT];
        bad[0] = (float)NAN;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
        bad[0] = (float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
        bad[0] = -(float)INFINITY;
        EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, bad, ACT, next_obs, OBS, &info));
    }
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));

    /* The rejected steps changed nothing: a twin environment that never saw them agrees bit
     * for bit. */
    {
        cac_env *twin = NULL;
        float tobs[OBS], tnext[OBS];
        cac_step_info tinfo;
        EXPECT_OK(cac_env_create("cartpole", "max_steps=500", 3, &twin));
        if (twin) {
            EXPECT_OK(cac_env_reset(twin, tobs, OBS));
            CHECK(memcmp(tobs, obs, sizeof obs) == 0);
            EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
            EXPECT_OK(cac_env_step(twin, action, ACT, tnext, OBS, &tinfo));
            CHECK(memcmp(tnext, next_obs, sizeof tnext) == 0);
            CHECK(memcmp(&tinfo, &info, sizeof info) == 0);
            cac_env_destroy(twin);
        }
    }
    CHECK(info.r1 > 0.0f && info.r1 <= 1.0f);
    CHECK(info.terminated == 0 && info.truncated == 0 && info.unsafe == 0 && info.collided == 0);

    /* describe */
    written = 777;
    memset(buf, 'Z', sizeof buf);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "env", cac_env_describe(NULL, buf, sizeof buf, &written));
    CHECK(written == 777 && buf[0] == 'Z');
    needed = 0;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_describe(env, NULL, 0, &needed));
    CHECK(needed > 1 && needed < sizeof buf);
    if (needed > 1 && needed < sizeof buf) {
        written = 12345;
        memset(buf, 'Z', sizeof buf);
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL,
                   cac_env_describe(env, buf, needed - 1, &written));
        CHECK(written == needed);
        CHECK(buf[0] == 'Z' && buf[needed - 2] == 'Z'); /* untouched */
        memset(buf, 'Z', sizeof buf);
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL, cac_env_describe(env, buf, 1, &written));
        CHECK(buf[0] == 'Z');
        EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, NULL, cac_env_describe(env, buf, 1, NULL));
        written = 12345;
        EXPECT_OK(cac_env_describe(env, buf, needed, &written));
        CHECK(written == needed - 1);
        CHECK(buf[needed - 1] == '\0' && strlen(buf) == needed - 1);
        CHECK(buf[0] == '{' && buf[needed - 2] == '}');
        CHECK(strstr(buf, "cartpole") != NULL);
        EXPECT_OK(cac_env_describe(env, buf, sizeof buf, NULL));
        CHECK(strlen(buf) == needed - 1);
    }

    /* run until the episode ends, then step is BAD_STATE until the next reset */
    done = 0;
    action[0] = 1.0f;
    for (steps = 0; steps < 1000 && !done; ++steps) {
        cac_status s = cac_env_step(env, action, ACT, next_obs, OBS, &info);
        if (s != CAC_OK) break;
        done = info.terminated || info.truncated;
    }
    CHECK(done && info.terminated);
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, ACT, next_obs, OBS, &info));
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, ACT, next_obs, OBS, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    EXPECT_OK(cac_env_reset(env, obs, OBS));
    EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
    cac_env_destroy(env);

    /* truncation by the time limit */
    env = NULL;
    EXPECT_OK(cac_env_create("cartpole", "max_steps=3", 3, &env));
    if (env) {
        int k;
        action[0] = 0.0f;
        EXPECT_OK(cac_env_reset(env, obs, OBS));
        for (k = 0; k < 3; ++k) EXPECT_OK(cac_env_step(env, action, ACT, next_obs, OBS, &info));
        CHECK(info.truncated == 1 && info.terminated == 0);
        EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, ACT, next_obs, OBS, &info));
        cac_env_destroy(env);
    }
}

static void test_custom_env(void) {
    cac_env_callbacks cb = point_callbacks();
    point_env pe;
    cac_env *env = ENV_SENTINEL;
    float obs[1], next_obs[1], action[1] = {0.3f};
    cac_step_info info;
    char buf[512];
    size_t written;

    memset(&pe, 0, sizeof pe);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "callbacks", cac_env_create_custom(NULL, &pe, &env));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_env_create_custom(&cb, &pe, NULL));
    cb.reset = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "reset", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.step = NULL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "step", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.obs_dim = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "obs_dim", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.act_dim = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "act_dim", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.n_barriers = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "n_barriers", cac_env_create_custom(&cb, &pe, &env));
    cb = point_callbacks();
    cb.max_episode_steps = 0;
    EXPECT_ERR(CAC_ERR_INVALID_ARG, "max_episode_steps", cac_env_create_custom(&cb, &pe, &env));
    CHECK(env == ENV_SENTINEL);
    CHECK(pe.destroyed == 0); /* a failed create does not take ownership of `user` */

    /* destroy callback runs exactly once, at cac_env_destroy */
    cb = point_callbacks();
    env = NULL;
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &env));
    if (!env) return;
    cb.reset = NULL; /* the struct was copied */
    EXPECT_OK(cac_env_reset(env, obs, 1));
    EXPECT_OK(cac_env_step(env, action, 1, next_obs, 1, &info));
    EXPECT_OK(cac_env_describe(env, buf, sizeof buf, &written));
    CHECK(written == strlen(buf));
    CHECK(pe.destroyed == 0);
    cac_env_destroy(env);
    CHECK(pe.destroyed == 1);

    /* a failing reset callback: an error, not a crash, outputs untouched */
    memset(&pe, 0, sizeof pe);
    cb = point_callbacks();
    env = NULL;
    EXPECT_OK(cac_env_create_custom(&cb, &pe, &env));
    if (!env) return;
    pe.fail_reset = 3;
    fill_sentinel(obs, sizeof obs);
    EXPECT_ERR(CAC_ERR_INTERNAL, "reset", cac_env_reset(env, obs, 1));
    CHECK(is_sentinel(obs, sizeof obs));
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, 1, next_obs, 1, &info));
    pe.fail_reset = 0;
    EXPECT_OK(cac_env_reset(env, obs, 1));

    /* a failing step callback */
    pe.fail_step_at = pe.steps + 1;
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    EXPECT_ERR(CAC_ERR_INTERNAL, "step", cac_env_step(env, action, 1, next_obs, 1, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    pe.fail_step_at = 0;
    /* the episode ended with the failure; the next call must be reset */
    EXPECT_ERR(CAC_ERR_BAD_STATE, NULL, cac_env_step(env, action, 1, next_obs, 1, &info));
    EXPECT_OK(cac_env_reset(env, obs, 1));
    EXPECT_OK(cac_env_step(env, action, 1, next_obs, 1, &info));

    /* a callback that writes NaN into the observation */
    pe.nan_step = 1;
    fill_sentinel(next_obs, sizeof next_obs);
    fill_sentinel(&info, sizeof info);
    {
        cac_status s = cac_env_step(env, action, 1, next_obs, 1, &info);
        CHECK(s != CAC_OK);
        CHECK(is_sentinel(next_obs, sizeof next_obs) && is_sentinel(&info, sizeof info));
    }
    pe.nan_step = 0;
    cac_env_destroy(env);
    CHECK(pe.destroyed == 1);
}

/* auv_pool through the public header: dimensions, options naming the key, describe's
 * buffer rules, refusal of non-finite actions, and that a collision ends the episode as
 * an unsafe, terminated step. */
static void test_auv_pool(void) {
    cac_env *env = ENV_SENTINEL;
    const char *bad[][2] = {
        {"obstacles=-1", "obstacles"},
        {"beams=0", "beams"},
        {"dt=0", "dt"},
        {"start_corner=4", "start_corner"},
        {"pool_half_size=abc", "pool_half_size"},
        {"start_offset=6", "start_offset"},
        {"max_range=-3", "max_range"},
        {"hull_width=nan", "hull_width"},
        {"force_mag=10", "force_mag"},
        {"goal_radius=0", "goal_radius"},
    };
    float obs[17], next_obs[17], action[1] = {0.0f}, nan_action[1];
    cac_step_info info;
    size_t od = 0, ad = 0, needed = 0, written = 0, i;
    char *buf = NULL;
    int steps = 0, obstacles = 0;
    const char *p;

    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        env = ENV_SENTINEL;
        EXPECT_ERR(CAC_ERR_INVALID_ARG, bad[i][1], cac_env_create("auv_pool", bad[i][0], 1, &env));
        CHECK(env == ENV_SENTINEL);
    }
    env = NULL;
    EXPECT_OK(cac_env_create("auv_pool", "beams=5", 1, &env));
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == 13 && ad == 1);
    cac_env_destroy(env);
    env = NULL;
    EXPECT_OK(cac_env_create("auv_pool", NULL, 2, &env));
    if (!env) return;
    EXPECT_OK(cac_env_dims(env, &od, &ad));
    CHECK(od == 17 && ad == 1);
    EXPECT_OK(cac_env_reset(env, obs, 17));

    /* describe: ask for the size, then exactly that capacity; one byte less fails. */
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "capacity", cac_env_describe(env, NULL, 0, &needed));
    CHECK(needed > 100);
    buf = (char *)malloc(needed);
    if (!buf) return;
    fill_sentinel(buf, needed);
    written = 12345;
    EXPECT_ERR(CAC_ERR_BUFFER_TOO_SMALL, "needed",
               cac_env_describe(env, buf, needed - 1, &written));
    CHECK(is_sentinel(buf, needed) && written == needed);
    EXPECT_OK(cac_env_describe(env, buf, needed, &written));
    CHECK(written == needed - 1 && buf[written] == '\0' && strlen(buf) == written);
    CHECK(strstr(buf, "\"env\":\"auv_pool\"") != NULL && strstr(buf, "\"goal\"") != NULL);
    p = strstr(buf, "\"obstacles\":[");
    for (; p && (p = strstr(p, "\"length\":1,\"width\":1")) != NULL; ++p) ++obstacles;
    CHECK(obstacles == 9);

    /* A NaN action is refused and changes nothing. */
    nan_action[0] = NAN;
    fill_sentinel(next_obs, sizeof next_obs);
    EXPECT_ERR(CAC_ERR_NONFINITE, "action", cac_env_step(env, nan_action, 1, next_obs, 17, &info));
    CHECK(is_sentinel(next_obs, sizeof next_obs));

    /* Straight ahead from the corner: the vehicle ends at an obstacle, a wall or the goal. */
    do {
        EXPECT_OK(cac_env_step(env, action, 1, next_obs, 17, &info));
        ++steps;
    } while (!info.terminated && !info.truncated && steps < 3000);
    CHECK(info.terminated && steps < 2000);
    CHECK(info.collided ? (info.unsafe && info.barrier < 0 && !info.goal_reached)
                        : info.goal_reached);
    EXPECT_ERR(CAC_ERR_BAD_STATE, "reset", cac_env_step(env, action, 1, next_obs, 17, &info));
    free(buf);
    cac_env_destroy(env);
}

int main(void) {
    test_env_create_errors();
    test_env_calls();
    test_custom_env();
    test_auv_pool();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
