/* The safety runtime on a trained auv_pool agent: certify its safety critic for the
 * delivered policy, calibrate `certified`, export the certificate file, and check the
 * certificate on held-out states of fresh layouts (resets and states the policy visits).
 */
#define _GNU_SOURCE
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cac/cac.h"
#include "example_util.h"
#include "rank_stats.h"

/* What the progress callback keeps between calls: the fit phase's rate is measured from its
 * first report, since the stats' elapsed time includes the rollouts. */
/* Held-out: states of fresh layouts (every other one a reset, the rest after a uniform
 * number of policy steps), each rolled `horizon` steps under the exported agent's policy. */
static int heldout(cac_agent *agent, const char *env_options, unsigned n, unsigned horizon,
                   unsigned long long seed) {
    cac_env *env = NULL;
    double *cert = calloc(n, sizeof *cert);
    int *stays = calloc(n, sizeof *stays), status = 1;
    unsigned i, certified = 0, certified_unsafe = 0, safe = 0, safe_certified = 0;
    unsigned rng = (unsigned)seed;
    if (!cert || !stays) goto done;
    if (check(cac_env_create("auv_pool", env_options, seed, &env), "cac_env_create")) goto done;
    size_t obs_dim, act_dim;
    if (check(cac_env_dims(env, &obs_dim, &act_dim), "cac_env_dims")) goto done;
    for (i = 0; i < n; ++i) {
        float obs[CAC_MAX_OBS_DIM], act;
        cac_safety s;
        cac_step_info info;
        unsigned t, walk = 0, unsafe = 0, ended = 0;
        if (check(cac_env_reset(env, obs, obs_dim), "cac_env_reset")) goto done;
        if (i % 2) {
            rng = rng * 1664525u + 1013904223u;
            walk = 1 + (rng >> 8) % horizon;
        }
        for (t = 0; t < walk && !ended; ++t) {
            if (check(cac_agent_act(agent, obs, obs_dim, 1, &act, 1), "cac_agent_act")) goto done;
            float next[CAC_MAX_OBS_DIM];
            if (check(cac_env_step(env, &act, 1, next, obs_dim, &info), "cac_env_step")) goto done;
            if (info.terminated || info.truncated)
                ended = 1;
            else
                memcpy(obs, next, obs_dim * sizeof *obs);
        }
        if (ended) { /* the walk ended the episode: draw this state again from a reset */
            --i;
            continue;
        }
        if (check(cac_query_safety(agent, obs, obs_dim, NULL, 0, &s), "cac_query_safety"))
            goto done;
        for (t = 0; t < horizon; ++t) {
            if (check(cac_agent_act(agent, obs, obs_dim, 1, &act, 1), "cac_agent_act")) goto done;
            if (check(cac_env_step(env, &act, 1, obs, obs_dim, &info), "cac_env_step")) goto done;
            if (info.unsafe || info.collided) unsafe = 1;
            if (info.terminated || info.truncated) break;
        }
        cert[i] = s.certificate;
        stays[i] = !unsafe;
        safe += !unsafe;
        if (s.certified) {
            ++certified;
            certified_unsafe += unsafe;
            safe_certified += !unsafe;
        }
    }
    printf(
        "held-out, %u states of fresh layouts (seed %llu): %u stay clear of the obstacles "
        "for %u steps; %u certified, %u of them unsafe (%.2f%%); certified share of the "
        "clear ones %.1f%%; AUROC %.3f\n",
        n, seed, safe, horizon, certified, certified_unsafe,
        certified ? 100.0 * certified_unsafe / certified : 0.0,
        safe ? 100.0 * safe_certified / safe : 0.0, auroc(cert, stays, n));
    status = 0;
done:
    cac_env_destroy(env);
    free(cert);
    free(stays);
    return status;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: certify_auv [options] AGENT_FILE\n"
            "  --certificate PATH          exported certificate file (default auv_pool.cac)\n"
            "  --certify-steps N           rollout steps of cac_certify (default 2000000; 0 skips\n"
            "                              certification, e.g. to calibrate for other outcomes)\n"
            "  --certify-options TEXT      options of cac_certify (default: its defaults)\n"
            "  --calibration-states N      states of cac_calibrate (default 3000)\n"
            "  --heldout N                 held-out states (default 1000)\n"
            "  --horizon STEPS             calibration horizon (default 459)\n"
            "  --seed N                    base seed of the environments (default 7)\n"
            "  --epsilon E                 risk level of `certified` (default 0.01)\n"
            "  --env-options TEXT          auv_pool options of every environment, e.g.\n"
            "                              safety_distance=0.5 for a barrier at near-contact\n"
            "  --calibration-options TEXT  other options for the calibration and held-out\n"
            "                              environments (what counts as unsafe there)\n"
            "  --help                      this text\n"
            "AGENT_FILE (a full auv_pool agent) is certified, calibrated at confidence 0.95 and\n"
            "saved again in place. Whole numbers take a k or M suffix (2M = 2000000).\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"certificate", required_argument, 0, 'o'},
                                             {"certify-steps", required_argument, 0, 's'},
                                             {"certify-options", required_argument, 0, 'O'},
                                             {"calibration-states", required_argument, 0, 'c'},
                                             {"heldout", required_argument, 0, 'H'},
                                             {"horizon", required_argument, 0, 'T'},
                                             {"seed", required_argument, 0, 'S'},
                                             {"epsilon", required_argument, 0, 'e'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"calibration-options", required_argument, 0, 'K'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *certificate = "auv_pool.cac", *env_options = NULL, *calibration_options = NULL;
    const char *certify_options = NULL;
    double epsilon = 0.01;
    char eps_option[64];
    unsigned long long steps = 2000000, seed = 7;
    unsigned states = 3000, held = 1000, horizon = 459;
    cac_agent *agent = NULL, *exported = NULL;
    cac_env *env = NULL;
    cac_calibration cal;
    double start = now_seconds();
    certify_clock timing = certify_clock_start(250000);
    const char *prog = "certify_auv";
    int opt, ok = 1, status = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'o':
                certificate = optarg;
                break;
            case 'E':
                env_options = optarg;
                break;
            case 'O':
                certify_options = optarg;
                break;
            case 'K':
                calibration_options = optarg;
                break;
            case 'e':
                ok = parse_real(prog, "epsilon", optarg, 0, 1, &epsilon);
                break;
            case 's':
                ok = parse_count(prog, "certify-steps", optarg, 0, 1000000000000ULL, &steps);
                break;
            case 'c':
                ok = parse_count_u(prog, "calibration-states", optarg, 100, 1000000, &states);
                break;
            case 'H':
                ok = parse_count_u(prog, "heldout", optarg, 1, 10000000, &held);
                break;
            case 'T':
                ok = parse_count_u(prog, "horizon", optarg, 1, 1000000, &horizon);
                break;
            case 'S':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &seed);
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
    if (optind + 1 != argc) {
        usage(stderr);
        return EXIT_USAGE;
    }
    if (make_parent_dirs(prog, certificate)) return 1;
    timing.start = start;
    if (check(cac_agent_load(argv[optind], &agent), "cac_agent_load")) return 1;
    if (check(cac_env_create("auv_pool", env_options, seed, &env), "cac_env_create")) goto done;
    /* Certification fits the critic to this environment: in other dynamics than training's
     * it certifies a policy where it never learned. */
    warn_other_env(prog, agent, env);
    printf("certifying %s: %llu rollout steps on auv_pool layouts (seed %llu, options '%s')\n",
           argv[optind], steps, seed, env_options ? env_options : "");
    /* --certify-steps 0: calibrate an agent certified before, e.g. for other outcomes. */
    if (steps > 0 &&
        check(cac_certify(agent, env, steps, certify_options, certify_progress, &timing),
              "cac_certify"))
        goto done;
    snprintf(eps_option, sizeof eps_option, "epsilon=%.17g", epsilon);
    if (check(cac_agent_set_options(agent, eps_option), "cac_agent_set_options")) goto done;
    cac_env_destroy(env);
    env = NULL;
    if (check(cac_env_create("auv_pool", calibration_options ? calibration_options : env_options,
                             seed + 1, &env),
              "cac_env_create"))
        goto done;
    if (check(cac_calibrate(agent, env, states, horizon, 0.95, &cal), "cac_calibrate")) goto done;
    printf(
        "calibrated on %u states (%u unsafe within %u steps): threshold %.6f certifies %u, "
        "%u of them unsafe; P(unsafe | certified) <= %.4f at 95%% confidence; AUROC %.3f "
        "(%.0f s)\n",
        cal.states, cal.unsafe, cal.horizon, cal.threshold, cal.certified, cal.certified_unsafe,
        cal.risk_bound, cal.auroc, now_seconds() - start);
    if (check(cac_agent_save(agent, argv[optind]), "cac_agent_save")) goto done;
    if (check(cac_agent_export(agent, certificate), "cac_agent_export")) goto done;
    if (check(cac_agent_load(certificate, &exported), "cac_agent_load")) goto done;
    printf("exported %s\n", certificate);
    if (heldout(exported, calibration_options ? calibration_options : env_options, held, horizon,
                seed + 100))
        goto done;
    status = 0;
done:
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    cac_agent_destroy(exported);
    return status;
}
