/* How far the half-precision safety queries (option query_precision=half) answer from the
 * float ones, on the states a trained agent actually visits.
 *
 * Loads AGENT twice, sets query_precision=float on the first copy and half on the second
 * (an agent's own setting may be either: auto is half for 3x256 critics), runs the first
 * copy's deterministic policy in ENV and, at every state, asks both for V1(s) and for
 * Q1(s, a) of the action taken. Prints the number of queries, the largest and mean absolute
 * difference of the value, the largest difference of the certificate, and how many
 * answers disagree on `certified`.
 *
 * usage: query_precision AGENT.cac ENV [--episodes N] [--seed S] [--env-options "k=v;..."]
 *   ENV              cartpole or auv_pool
 *   --episodes N     episodes to run; default 20
 *   --seed S         seed of the environment; default 1
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cac/cac.h"

#define MAX_OBS 64
#define MAX_ACT 8

static int fail(cac_status s, const char *what) {
    fprintf(stderr, "query_precision: %s failed: %s (%s)\n", what, cac_status_string(s),
            cac_last_error());
    return 1;
}

typedef struct stats {
    unsigned long queries, disagreements;
    double max_value, sum_value, max_certificate;
} stats;

static void compare(stats *st, const cac_safety *full, const cac_safety *half) {
    const double dv = fabs((double)full->value - (double)half->value);
    const double dc = fabs((double)full->certificate - (double)half->certificate);
    ++st->queries;
    st->sum_value += dv;
    if (dv > st->max_value) st->max_value = dv;
    if (dc > st->max_certificate) st->max_certificate = dc;
    if (full->certified != half->certified) ++st->disagreements;
}

int main(int argc, char **argv) {
    const char *env_options = "";
    unsigned long episodes = 20, seed = 1, e;
    cac_agent *full = NULL, *half = NULL;
    cac_env *env = NULL;
    size_t obs_dim, act_dim, aobs, aact;
    float obs[MAX_OBS], action[MAX_ACT];
    stats st = {0, 0, 0.0, 0.0, 0.0};
    cac_status s;
    int i, rc = 1;
    if (argc < 3) {
        fprintf(stderr,
                "usage: %s AGENT.cac ENV [--episodes N] [--seed S] [--env-options \"k=v;...\"]\n",
                argv[0]);
        return 2;
    }
    for (i = 3; i + 1 < argc; i += 2) {
        char *end = NULL;
        if (!strcmp(argv[i], "--env-options")) {
            env_options = argv[i + 1];
            continue;
        }
        if (!strcmp(argv[i], "--episodes"))
            episodes = strtoul(argv[i + 1], &end, 10);
        else if (!strcmp(argv[i], "--seed"))
            seed = strtoul(argv[i + 1], &end, 10);
        if (!end || *end || end == argv[i + 1]) break;
    }
    if (i < argc) {
        fprintf(stderr, "query_precision: bad argument '%s'\n", argv[i]);
        return 2;
    }
    if ((s = cac_agent_load(argv[1], &full)) != CAC_OK) return fail(s, "cac_agent_load");
    if ((s = cac_agent_load(argv[1], &half)) != CAC_OK) {
        rc = fail(s, "cac_agent_load");
        goto done;
    }
    if ((s = cac_agent_set_options(full, "query_precision=float")) != CAC_OK ||
        (s = cac_agent_set_options(half, "query_precision=half")) != CAC_OK) {
        rc = fail(s, "cac_agent_set_options");
        goto done;
    }
    if ((s = cac_env_create(argv[2], env_options, seed, &env)) != CAC_OK) {
        rc = fail(s, "cac_env_create");
        goto done;
    }
    cac_env_dims(env, &obs_dim, &act_dim);
    cac_agent_dims(full, &aobs, &aact);
    if (obs_dim != aobs || act_dim != aact || obs_dim > MAX_OBS || act_dim > MAX_ACT) {
        fprintf(stderr, "query_precision: agent (%zu, %zu) and %s (%zu, %zu) do not match\n", aobs,
                aact, argv[2], obs_dim, act_dim);
        goto done;
    }
    for (e = 0; e < episodes; ++e) {
        cac_step_info info;
        if ((s = cac_env_reset(env, obs, obs_dim)) != CAC_OK) {
            rc = fail(s, "cac_env_reset");
            goto done;
        }
        do {
            cac_safety vf, vh, qf, qh;
            if ((s = cac_agent_act(full, obs, obs_dim, 1, action, act_dim)) != CAC_OK ||
                (s = cac_query_safety(full, obs, obs_dim, NULL, 0, &vf)) != CAC_OK ||
                (s = cac_query_safety(half, obs, obs_dim, NULL, 0, &vh)) != CAC_OK ||
                (s = cac_query_safety(full, obs, obs_dim, action, act_dim, &qf)) != CAC_OK ||
                (s = cac_query_safety(half, obs, obs_dim, action, act_dim, &qh)) != CAC_OK) {
                rc = fail(s, "act or query");
                goto done;
            }
            compare(&st, &vf, &vh);
            compare(&st, &qf, &qh);
            if ((s = cac_env_step(env, action, act_dim, obs, obs_dim, &info)) != CAC_OK) {
                rc = fail(s, "cac_env_step");
                goto done;
            }
        } while (!info.terminated && !info.truncated);
    }
    printf(
        "%s on %s, %lu episodes, seed %lu: %lu queries (V and Q), |value half - float| "
        "max %.3g mean %.3g, |certificate| max %.3g, certified disagrees %lu\n",
        argv[1], argv[2], episodes, seed, st.queries, st.max_value,
        st.queries ? st.sum_value / (double)st.queries : 0.0, st.max_certificate, st.disagreements);
    rc = 0;
done:
    cac_env_destroy(env);
    cac_agent_destroy(half);
    cac_agent_destroy(full);
    return rc;
}
