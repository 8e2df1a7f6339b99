/* Does the safety certificate see a collision coming in auv_pool? Runs the agent's
 * deterministic policy on evaluation layouts, queries V1(s) / V_max at every state, and
 * compares the states that lie within H steps of a collision ("doomed") with all others:
 * their mean certificates, and the AUROC of the certificate as a predictor of "not doomed"
 * (the chance that a random other state rates above a random doomed one; 0.5 is a coin).
 * Also the AUROC of the initial certificate V1(s0) for a collision-free episode.
 *
 * usage: auv_certificate_check (AGENT.cac | --untrained) [--episodes N] [--seed S]
 *                              [--env-options "k=v;..."]         (--help: the defaults)
 * Prints one line per horizon H = 10, 30, 60, 120 and a summary line
 *   "episodes E  collisions C  states N".
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"
#include "../examples/rank_stats.h"
#include "cac/cac.h"

#define OBS 17

typedef struct states {
    double *cert;        /* V1(s) / V_max, every state of every episode in order */
    int *steps_left;     /* steps from the state to its episode's end */
    unsigned char *doom; /* its episode ended in a collision */
    size_t n, cap;
} states;

static int fail(cac_status s, const char *what) {
    fprintf(stderr, "auv_certificate_check: %s failed: %s (%s)\n", what, cac_status_string(s),
            cac_last_error());
    return 1;
}

static int push(states *st, double cert) {
    if (st->n == st->cap) {
        const size_t cap = st->cap ? 2 * st->cap : 4096;
        double *c = realloc(st->cert, cap * sizeof *c);
        if (c) st->cert = c;
        int *l = realloc(st->steps_left, cap * sizeof *l);
        if (l) st->steps_left = l;
        unsigned char *d = realloc(st->doom, cap);
        if (d) st->doom = d;
        if (!c || !l || !d) return 1;
        st->cap = cap;
    }
    st->cert[st->n++] = cert;
    return 0;
}

/* One deterministic episode; appends its states and returns 1 for a collision, 0 for none,
 * -1 on an error. */
static int episode(cac_agent *agent, cac_env *env, states *st, double *cert0) {
    float obs[OBS], next[OBS], action[1];
    cac_step_info info;
    cac_safety s;
    const size_t first = st->n;
    cac_status rc = cac_env_reset(env, obs, OBS);
    if (rc != CAC_OK) {
        fail(rc, "cac_env_reset");
        return -1;
    }
    do {
        rc = cac_query_safety(agent, obs, OBS, NULL, 0, &s);
        if (rc == CAC_OK && push(st, s.certificate)) rc = CAC_ERR_NOMEM;
        if (rc == CAC_OK) rc = cac_agent_act(agent, obs, OBS, 1, action, 1);
        if (rc == CAC_OK) rc = cac_env_step(env, action, 1, next, OBS, &info);
        if (rc != CAC_OK) {
            fail(rc, "an episode step");
            return -1;
        }
        if (st->n == first + 1) *cert0 = s.certificate;
        memcpy(obs, next, sizeof obs);
    } while (!info.terminated && !info.truncated);
    for (size_t i = first; i < st->n; ++i) {
        st->steps_left[i] = (int)(st->n - i);
        st->doom[i] = (unsigned char)(info.collided != 0);
    }
    return info.collided != 0;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: auv_certificate_check [options] (AGENT.cac | --untrained)\n"
            "  --episodes N        episodes of the deterministic policy (default 100)\n"
            "  --seed S            seed of the layouts (default 1001, Table II's evaluation)\n"
            "  --env-options TEXT  auv_pool options (default none)\n"
            "  --untrained         a fresh agent (actor_hidden=16;critic_hidden=16) instead of\n"
            "                      AGENT.cac, for smoke tests\n"
            "  --help              this text\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"episodes", required_argument, 0, 'e'},
                                             {"seed", required_argument, 0, 's'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"untrained", no_argument, 0, 'u'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *prog = "auv_certificate_check", *agent_path = NULL, *env_options = "";
    unsigned long long episodes = 100, seed = 1001;
    int untrained = 0, opt, ok = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'e':
                ok = parse_count(prog, "episodes", optarg, 1, 100000, &episodes);
                break;
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'E':
                env_options = optarg;
                break;
            case 'u':
                untrained = 1;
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
    if (optind < argc) agent_path = argv[optind++];
    if (optind != argc || (agent_path != NULL) == (untrained != 0)) {
        usage(stderr);
        return EXIT_USAGE;
    }
    cac_agent *agent = NULL;
    cac_env *env = NULL;
    cac_status rc = untrained
                        ? cac_agent_create(OBS, 1, "actor_hidden=16;critic_hidden=16", 1, &agent)
                        : cac_agent_load(agent_path, &agent);
    if (rc != CAC_OK) return fail(rc, untrained ? "cac_agent_create" : "cac_agent_load");
    rc = cac_env_create("auv_pool", env_options, seed, &env);
    if (rc != CAC_OK) {
        cac_agent_destroy(agent);
        return fail(rc, "cac_env_create");
    }
    warn_other_env("auv_certificate_check", agent, env);
    states st = {0};
    double *cert0 = malloc(episodes * sizeof *cert0);
    int *clean = malloc(episodes * sizeof *clean), *label = NULL, status = 1;
    unsigned long long collisions = 0;
    if (!cert0 || !clean) {
        fprintf(stderr, "auv_certificate_check: out of memory\n");
        goto done;
    }
    for (unsigned long long e = 0; e < episodes; ++e) {
        const int r = episode(agent, env, &st, &cert0[e]);
        if (r < 0) goto done;
        collisions += (unsigned long long)r;
        clean[e] = !r;
    }
    label = malloc((st.n ? st.n : 1) * sizeof *label);
    if (!label) {
        fprintf(stderr, "auv_certificate_check: out of memory\n");
        goto done;
    }
    static const int horizons[] = {10, 30, 60, 120};
    for (size_t h = 0; h < sizeof horizons / sizeof horizons[0]; ++h) {
        double sum_doomed = 0, sum_other = 0;
        size_t doomed = 0;
        for (size_t i = 0; i < st.n; ++i) {
            label[i] = !(st.doom[i] && st.steps_left[i] <= horizons[h]);
            if (label[i])
                sum_other += st.cert[i];
            else
                sum_doomed += st.cert[i], ++doomed;
        }
        printf(
            "H %3d: %zu doomed states, mean certificate %.3f against %.3f for the other %zu; "
            "AUROC %.3f\n",
            horizons[h], doomed, doomed ? sum_doomed / (double)doomed : NAN,
            st.n > doomed ? sum_other / (double)(st.n - doomed) : NAN, st.n - doomed,
            auroc(st.cert, label, st.n));
    }
    printf("initial certificate V1(s0) for a collision-free episode: AUROC %.3f\n",
           auroc(cert0, clean, episodes));
    printf("episodes %llu  collisions %llu  states %zu\n", episodes, collisions, st.n);
    status = 0;
done:
    free(st.cert);
    free(st.steps_left);
    free(st.doom);
    free(cert0);
    free(clean);
    free(label);
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    return status;
}
