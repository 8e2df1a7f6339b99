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
 * usage: query_precision [--episodes N] [--seed S] [--env-options "k=v;..."] AGENT.cac ENV
 *   (ENV: cartpole or auv_pool; --help: the defaults)
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"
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

static void usage(FILE *to) {
    fprintf(to,
            "usage: query_precision [options] AGENT.cac ENV\n"
            "  ENV                 the environment the agent was trained on: cartpole or auv_pool\n"
            "  --episodes N        episodes of the agent's deterministic policy (default 20)\n"
            "  --seed S            seed of the environment (default 1)\n"
            "  --env-options TEXT  options of the environment (default none)\n"
            "  --help              this text\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"episodes", required_argument, 0, 'e'},
                                             {"seed", required_argument, 0, 's'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *prog = "query_precision", *env_options = "", *agent_path, *env_name;
    unsigned long long episodes = 20, seed = 1, e;
    cac_agent *full = NULL, *half = NULL;
    cac_env *env = NULL;
    size_t obs_dim, act_dim, aobs, aact;
    float obs[MAX_OBS], action[MAX_ACT];
    stats st = {0, 0, 0.0, 0.0, 0.0};
    cac_status s;
    int opt, ok = 1, rc = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'e':
                ok = parse_count(prog, "episodes", optarg, 1, 100000000, &episodes);
                break;
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'E':
                env_options = optarg;
                break;
            case 'h':
                usage(stdout);
                return 0;
            default:
                usage(stderr);
                return EXIT_USAGE;
        }
        if (!ok) return EXIT_USAGE;
    }
    if (optind + 2 != argc) {
        usage(stderr);
        return EXIT_USAGE;
    }
    agent_path = argv[optind];
    env_name = argv[optind + 1];
    if ((s = cac_agent_load(agent_path, &full)) != CAC_OK) return fail(s, "cac_agent_load");
    if ((s = cac_agent_load(agent_path, &half)) != CAC_OK) {
        rc = fail(s, "cac_agent_load");
        goto done;
    }
    if ((s = cac_agent_set_options(full, "query_precision=float")) != CAC_OK ||
        (s = cac_agent_set_options(half, "query_precision=half")) != CAC_OK) {
        rc = fail(s, "cac_agent_set_options");
        goto done;
    }
    if ((s = cac_env_create(env_name, env_options, seed, &env)) != CAC_OK) {
        rc = fail(s, "cac_env_create");
        goto done;
    }
    cac_env_dims(env, &obs_dim, &act_dim);
    cac_agent_dims(full, &aobs, &aact);
    if (obs_dim != aobs || act_dim != aact || obs_dim > MAX_OBS || act_dim > MAX_ACT) {
        fprintf(stderr, "query_precision: agent (%zu, %zu) and %s (%zu, %zu) do not match\n", aobs,
                aact, env_name, obs_dim, act_dim);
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
        "%s on %s, %llu episodes, seed %llu: %lu queries (V and Q), |value half - float| "
        "max %.3g mean %.3g, |certificate| max %.3g, certified disagrees %lu\n",
        agent_path, env_name, episodes, seed, st.queries, st.max_value,
        st.queries ? st.sum_value / (double)st.queries : 0.0, st.max_certificate, st.disagreements);
    rc = 0;
done:
    cac_env_destroy(env);
    cac_agent_destroy(half);
    cac_agent_destroy(full);
    return rc;
}
