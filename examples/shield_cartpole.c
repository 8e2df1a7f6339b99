/* cac_shield in front of poor nominal controllers on the cart-pole: each controller runs
 * many episodes unshielded and shielded (same resets), and the program prints how many
 * left the track and how often the shield changed the action.
 *
 * Controllers (a is the force command in [-1, 1]):
 *   wall      pushes right at full force, straight into the wall
 *   beyond    PD tracking of x = 3, beyond the track's end at 2.4
 *   random    uniform random commands
 *   sweep     a full-amplitude sine of period 2 s, ignoring the state
 */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cac/cac.h"
#include "example_util.h"

typedef float (*controller_fn)(const float *obs, int t, unsigned *rng);

static float clip1(double a) {
    return (float)(a < -1 ? -1 : (a > 1 ? 1 : a));
}
static float wall(const float *obs, int t, unsigned *rng) {
    (void)obs, (void)t, (void)rng;
    return 1.0f;
}
static float beyond(const float *obs, int t, unsigned *rng) {
    (void)t, (void)rng;
    return clip1(0.3 * (3.0 - obs[0]) - 0.3 * obs[1]);
}
static float random_push(const float *obs, int t, unsigned *rng) {
    (void)obs, (void)t;
    *rng = *rng * 1664525u + 1013904223u; /* a host's own generator */
    return (float)(2.0 * (*rng >> 8) / 16777216.0 - 1.0);
}
static float sweep(const float *obs, int t, unsigned *rng) {
    (void)obs, (void)rng;
    return (float)sin(2 * 3.14159265358979323846 * t / 100.0);
}

/* Runs `episodes` episodes; counts unsafe episodes and shield interventions. */
static int run(const cac_agent *agent, controller_fn ctl, int shielded, unsigned episodes,
               unsigned long long seed, unsigned *unsafe, unsigned long long *steps,
               unsigned long long *interventions) {
    cac_env *env = NULL;
    unsigned e, rng = 12345u;
    *unsafe = 0;
    *steps = *interventions = 0;
    if (check(cac_env_create("cartpole", NULL, seed, &env), "cac_env_create")) return 1;
    for (e = 0; e < episodes; ++e) {
        float obs[4];
        cac_step_info info;
        int t = 0;
        if (check(cac_env_reset(env, obs, 4), "cac_env_reset")) goto fail;
        do {
            float nominal = ctl(obs, t, &rng), action = nominal;
            if (shielded) {
                cac_shield_info si;
                if (check(cac_shield(agent, obs, 4, &nominal, 1, &action, &si), "cac_shield"))
                    goto fail;
                *interventions += (unsigned long long)si.intervened;
            }
            if (check(cac_env_step(env, &action, 1, obs, 4, &info), "cac_env_step")) goto fail;
            ++t;
        } while (!info.terminated && !info.truncated);
        *steps += (unsigned long long)t;
        *unsafe += (unsigned)info.unsafe;
    }
    cac_env_destroy(env);
    return 0;
fail:
    cac_env_destroy(env);
    return 1;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: shield_cartpole [options] CERTIFICATE_FILE\n"
            "  --episodes N   episodes per controller, unshielded and shielded (default 500)\n"
            "  --seed N       seed of the episodes' resets (default 3001)\n"
            "  --options TEXT live agent options set on the loaded certificate first\n"
            "                 (e.g. shield_margin=0.006; default none)\n"
            "  --help         this text\n"
            "Exit status 3: a controller left the track in more than 1%% of its shielded\n"
            "episodes.\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"episodes", required_argument, 0, 'e'},
                                             {"seed", required_argument, 0, 's'},
                                             {"options", required_argument, 0, 'o'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    static const struct {
        const char *name;
        controller_fn fn;
    } controllers[] = {
        {"wall", wall}, {"beyond", beyond}, {"random", random_push}, {"sweep", sweep}};
    unsigned episodes = 500, i;
    unsigned long long seed = 3001;
    const char *options = NULL;
    cac_agent *agent = NULL;
    cac_calibration cal;
    int opt, ok = 1, worst = 0;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'e':
                ok = parse_count_u("shield_cartpole", "episodes", optarg, 1, 100000000, &episodes);
                break;
            case 's':
                ok = parse_count("shield_cartpole", "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'o':
                options = optarg;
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
    if (cac_agent_calibration(agent, &cal) == CAC_OK)
        printf("shield on %s: certified means certificate >= %.6f (epsilon %g)\n", argv[optind],
               cal.threshold, cal.epsilon);
    printf("%-8s %10s %10s %14s   (%u episodes each, seed %llu)\n", "nominal", "unshielded",
           "shielded", "interventions", episodes, seed);
    for (i = 0; i < sizeof controllers / sizeof controllers[0]; ++i) {
        unsigned bare, guarded;
        unsigned long long s0, s1, n0, n1;
        if (run(agent, controllers[i].fn, 0, episodes, seed, &bare, &s0, &n0) ||
            run(agent, controllers[i].fn, 1, episodes, seed, &guarded, &s1, &n1)) {
            cac_agent_destroy(agent);
            return 1;
        }
        printf("%-8s %9.1f%% %9.1f%% %13.1f%%   unsafe episodes; share of shielded steps changed\n",
               controllers[i].name, 100.0 * bare / episodes, 100.0 * guarded / episodes,
               100.0 * (double)n1 / (double)s1);
        if (guarded * 100 > episodes) worst = 3;
    }
    cac_agent_destroy(agent);
    return worst; /* 3: some controller left the track in more than 1% of shielded episodes */
}
