/* cac_shield in front of a nominal controller on auv_pool: by default a pursuit controller
 * that steers straight at the goal and ignores the obstacles; with --nominal, the
 * deterministic policy of another agent file (a navigation policy shielded by a safety
 * policy's certificate). Each layout runs once unshielded and once shielded (the same
 * layouts, from one seed), and the program prints success and collision rates of both, how
 * often the shield changed the command, and the layouts whose collision only one run had.
 */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "cac/cac.h"
#include "example_util.h"

/* The pursuit controller reads the pose and goal entries 12..16 of the observation, where
 * every auv_pool puts them with the default 9 beams. */
#define POSE 12

static const double kPi = 3.14159265358979323846;

/* Yaw-rate command toward the goal: the bearing error, wrapped, with gain 2 (saturating). */
static float pursuit(const float *obs) {
    const double x = 5.0 * obs[POSE], y = 5.0 * obs[POSE + 1], yaw = kPi * obs[POSE + 2];
    const double gx = 5.0 * obs[POSE + 3], gy = 5.0 * obs[POSE + 4];
    double err = atan2(gy - y, gx - x) - yaw;
    while (err > kPi) err -= 2 * kPi;
    while (err < -kPi) err += 2 * kPi;
    err *= 2.0;
    return (float)(err > 1 ? 1 : (err < -1 ? -1 : err));
}

typedef struct tally {
    unsigned success, collision;
    unsigned long long steps, interventions;
    unsigned char *collided; /* per layout, for the pairs of the two runs */
} tally;

/* The nominal command: `controller`'s deterministic action, or pursuit's when it is NULL. */
static int nominal_command(cac_agent *controller, const float *obs, size_t obs_dim, float *out) {
    if (!controller) {
        *out = pursuit(obs);
        return 0;
    }
    return check(cac_agent_act(controller, obs, obs_dim, 1, out, 1), "cac_agent_act");
}

static int run(const cac_agent *agent, cac_agent *controller, int shielded, unsigned layouts,
               unsigned long long seed, const char *env_options, size_t obs_dim, tally *t) {
    cac_env *env = NULL;
    unsigned e;
    t->success = t->collision = 0;
    t->steps = t->interventions = 0;
    if (check(cac_env_create("auv_pool", env_options, seed, &env), "cac_env_create")) return 1;
    for (e = 0; e < layouts; ++e) {
        float obs[CAC_MAX_OBS_DIM];
        cac_step_info info;
        int collided = 0;
        if (check(cac_env_reset(env, obs, obs_dim), "cac_env_reset")) goto fail;
        do {
            float nominal, action;
            if (nominal_command(controller, obs, obs_dim, &nominal)) goto fail;
            action = nominal;
            if (shielded) {
                cac_shield_info si;
                if (check(cac_shield(agent, obs, obs_dim, &nominal, 1, &action, &si), "cac_shield"))
                    goto fail;
                t->interventions += (unsigned long long)si.intervened;
            }
            if (check(cac_env_step(env, &action, 1, obs, obs_dim, &info), "cac_env_step"))
                goto fail;
            collided |= info.collided;
            ++t->steps;
        } while (!info.terminated && !info.truncated);
        t->collided[e] = (unsigned char)collided;
        t->collision += (unsigned)collided;
        t->success += (unsigned)(info.goal_reached && !collided);
    }
    cac_env_destroy(env);
    return 0;
fail:
    cac_env_destroy(env);
    return 1;
}

/* Checks that an agent file (the certificate, or the --nominal agent: `flag` prefixes its
 * path in the messages) acts on this auv_pool, with at least min_obs observation entries,
 * and warns when it was trained in another one. */
static int fits_env(const char *flag, const char *path, const cac_agent *agent,
                    const cac_env *probe, size_t env_obs, size_t env_act, size_t min_obs) {
    char program[64];
    size_t obs_dim, act_dim;
    if (check(cac_agent_dims(agent, &obs_dim, &act_dim), "cac_agent_dims")) return 1;
    snprintf(program, sizeof program, "shield_auv%s%s", flag[0] ? ": " : "", flag);
    warn_other_env(program, agent, probe);
    if (obs_dim != env_obs || act_dim != env_act || obs_dim < min_obs) {
        fprintf(stderr,
                "%s%s%s: not an agent of this auv_pool (agent obs %zu, act %zu; environment obs "
                "%zu, act %zu)\n",
                flag, flag[0] ? " " : "", path, obs_dim, act_dim, env_obs, env_act);
        return 1;
    }
    return 0;
}

/* Loads the --nominal agent and checks that it acts on this auv_pool. */
static int load_nominal(const char *path, const cac_env *probe, size_t env_obs, size_t env_act,
                        cac_agent **controller) {
    if (check(cac_agent_load(path, controller), "cac_agent_load")) {
        fprintf(stderr, "shield_auv: --nominal %s could not be loaded\n", path);
        return 1;
    }
    return fits_env("--nominal", path, *controller, probe, env_obs, env_act, 0);
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: shield_auv [options] CERTIFICATE_FILE\n"
            "  --layouts N   layouts, each run unshielded and shielded (default 200)\n"
            "  --seed N      seed of the layouts (default 5001)\n"
            "  --env-options TEXT  auv_pool options (default none), those the agent was\n"
            "                trained with, e.g. previous_scan=15\n"
            "  --options TEXT  live agent options set on the loaded certificate first\n"
            "                (e.g. shield_margin=0.006; default none)\n"
            "  --nominal FILE  an agent file of the same auv_pool whose deterministic policy\n"
            "                gives the nominal command (default: the pursuit controller)\n"
            "  --help        this text\n"
            "CERTIFICATE_FILE: an agent of that auv_pool with 9 beams, e.g.\n"
            "models/auv_pool_previous_scan.cac with --env-options previous_scan=15.\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"layouts", required_argument, 0, 'n'},
                                             {"seed", required_argument, 0, 's'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"options", required_argument, 0, 'o'},
                                             {"nominal", required_argument, 0, 'N'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    unsigned layouts = 200;
    unsigned long long seed = 5001;
    const char *env_options = NULL, *options = NULL, *nominal_path = NULL;
    cac_env *probe = NULL;
    size_t env_obs = 0, env_act = 0;
    cac_agent *agent = NULL, *controller = NULL;
    tally bare = {0}, guarded = {0};
    unsigned only_bare = 0, only_guarded = 0, e;
    int opt, ok = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'n':
                ok = parse_count_u("shield_auv", "layouts", optarg, 1, 100000000, &layouts);
                break;
            case 's':
                ok = parse_count("shield_auv", "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'E':
                env_options = optarg;
                break;
            case 'o':
                options = optarg;
                break;
            case 'N':
                nominal_path = optarg;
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
    if (load_with_options(argv[optind], options, &agent)) return 1;
    if (check(cac_env_create("auv_pool", env_options, seed, &probe), "cac_env_create")) goto fail;
    if (check(cac_env_dims(probe, &env_obs, &env_act), "cac_env_dims")) goto fail;
    if (fits_env("", argv[optind], agent, probe, env_obs, env_act, POSE + 5)) goto fail;
    if (nominal_path && load_nominal(nominal_path, probe, env_obs, env_act, &controller)) goto fail;
    bare.collided = calloc(layouts, 1);
    guarded.collided = calloc(layouts, 1);
    if (!bare.collided || !guarded.collided) {
        fprintf(stderr, "shield_auv: out of memory for %u layouts\n", layouts);
        goto fail;
    }
    if (run(agent, controller, 0, layouts, seed, env_options, env_obs, &bare) ||
        run(agent, controller, 1, layouts, seed, env_options, env_obs, &guarded))
        goto fail;
    for (e = 0; e < layouts; ++e) {
        only_bare += bare.collided[e] && !guarded.collided[e];
        only_guarded += guarded.collided[e] && !bare.collided[e];
    }
    printf("%s on %u auv_pool layouts (seed %llu):\n", nominal_path ? nominal_path : "pursuit",
           layouts, seed);
    printf("  unshielded: success %.1f%%  collision %.1f%%\n", 100.0 * bare.success / layouts,
           100.0 * bare.collision / layouts);
    printf(
        "  shielded:   success %.1f%%  collision %.1f%%  (the shield changed %.1f%% of the "
        "commands)\n",
        100.0 * guarded.success / layouts, 100.0 * guarded.collision / layouts,
        100.0 * (double)guarded.interventions / (double)guarded.steps);
    printf("  layouts where only the unshielded run collided: %u; only the shielded: %u\n",
           only_bare, only_guarded);
    free(bare.collided);
    free(guarded.collided);
    cac_agent_destroy(controller);
    cac_env_destroy(probe);
    cac_agent_destroy(agent);
    return 0;
fail:
    free(bare.collided);
    free(guarded.collided);
    cac_env_destroy(probe);
    cac_agent_destroy(controller);
    cac_agent_destroy(agent);
    return 1;
}
