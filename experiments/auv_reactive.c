/* A reactive rule for auv_pool written by hand, no learning: a yardstick for Table II's
 * learned policies on the same evaluation layouts. The yaw-rate command is
 *
 *     a = clip(goal_gain * bearing_error + beam_gain * (left - right), -1, 1),
 *
 * with left and right the sums of the four beams on each side (in tenths of the 10 m
 * range), and a full turn toward the freer side whenever one of the three front beams
 * reads under --near metres.
 *
 * usage: auv_reactive [--episodes N] [--seed N] [--goal-gain G] [--beam-gain K]
 *                     [--near METRES] [--env-options "key=value;..."]   (--help: defaults)
 *
 * Prints success, collision and time-limit rates over the episodes and the mean length of
 * the successful ones, as table2's report counts them.
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"
#include "cac/cac.h"

#define BEAMS 9
#define OBS (BEAMS + 8)
#define PI 3.14159265358979323846

/* auv_pool's observation (docs/method.md): beams 0..8 (from -60 to +60 degrees, so 0 is
 * rightmost) over 10, then yaw rate, world velocity over 0.9 (2), x/5, y/5, yaw/pi, goal x/5,
 * y/5. */
static float command(const float *o, double goal_gain, double beam_gain, double near) {
    const double right = o[0] + o[1] + o[2] + o[3], left = o[5] + o[6] + o[7] + o[8];
    double front = o[3];
    if (o[4] < front) front = o[4];
    if (o[5] < front) front = o[5];
    const double dx = 5.0 * (o[15] - o[12]), dy = 5.0 * (o[16] - o[13]), yaw = PI * o[14];
    double err = atan2(dy, dx) - yaw;
    while (err > PI) err -= 2 * PI;
    while (err < -PI) err += 2 * PI;
    double a = goal_gain * err + beam_gain * (left - right);
    if (10.0 * front < near) a = left > right ? 1.0 : -1.0;
    return (float)(a > 1 ? 1 : (a < -1 ? -1 : a));
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: auv_reactive [options]\n"
            "  --episodes N        episodes (default 100)\n"
            "  --seed N            seed of the layouts (default 1001, Table II's evaluation)\n"
            "  --goal-gain G       gain on the bearing error to the goal (default 1)\n"
            "  --beam-gain K       gain on the left - right beam sums (default 1)\n"
            "  --near METRES       front range under which it turns fully (default 2)\n"
            "  --env-options TEXT  auv_pool options (default none)\n"
            "  --help              this text\n");
}

/* The number of beams cac_env_describe lists, or -1 when it cannot tell. */
static long beam_count(const cac_env *env) {
    size_t need = 0;
    if (cac_env_describe(env, NULL, 0, &need) != CAC_ERR_BUFFER_TOO_SMALL) return -1;
    char *text = malloc(need);
    long n = -1;
    if (text && cac_env_describe(env, text, need, &need) == CAC_OK) {
        const char *beams = strstr(text, "\"beams\":[");
        n = 0;
        for (const char *p = beams; p && (p = strstr(p, "\"angle\":")) != NULL; ++p) ++n;
    }
    free(text);
    return n;
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"episodes", required_argument, 0, 'e'},
                                             {"seed", required_argument, 0, 's'},
                                             {"goal-gain", required_argument, 0, 'g'},
                                             {"beam-gain", required_argument, 0, 'b'},
                                             {"near", required_argument, 0, 'n'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *prog = "auv_reactive";
    unsigned long long episodes = 100, seed = 1001;
    double goal_gain = 1.0, beam_gain = 1.0, near = 2.0;
    const char *env_options = "";
    int opt, ok = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'e':
                ok = parse_count(prog, "episodes", optarg, 1, 100000000, &episodes);
                break;
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'g':
                ok = parse_real(prog, "goal-gain", optarg, -1e6, 1e6, &goal_gain);
                break;
            case 'b':
                ok = parse_real(prog, "beam-gain", optarg, -1e6, 1e6, &beam_gain);
                break;
            case 'n':
                ok = parse_real(prog, "near", optarg, 0, 1e6, &near);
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
    if (optind != argc) {
        usage(stderr);
        return EXIT_USAGE;
    }
    cac_env *env = NULL;
    size_t obs_dim = 0, act_dim = 0;
    if (cac_env_create("auv_pool", env_options, seed, &env) != CAC_OK ||
        cac_env_dims(env, &obs_dim, &act_dim) != CAC_OK) {
        fprintf(stderr, "auv_reactive: cannot set up auv_pool: %s\n", cac_last_error());
        cac_env_destroy(env);
        return 1;
    }
    /* The rule reads the 9 beams and the pose at the front of the observation; a previous
       scan (previous_scan=K) only adds 9 entries after them. The size alone cannot tell
       that from 18 beams, so the beams are counted in the description. */
    const long beams = beam_count(env);
    if (beams != BEAMS || (obs_dim != OBS && obs_dim != OBS + BEAMS) || act_dim != 1) {
        fprintf(stderr,
                "auv_reactive: --env-options: the rule needs 9 beams, got %ld (an observation "
                "of %zu entries)\n",
                beams, obs_dim);
        cac_env_destroy(env);
        return EXIT_USAGE;
    }
    unsigned long long goals = 0, collisions = 0, timeouts = 0, goal_steps = 0;
    for (unsigned long long ep = 0; ep < episodes; ++ep) {
        float o[OBS + BEAMS], a[1];
        cac_step_info info;
        unsigned long long steps = 0;
        if (cac_env_reset(env, o, obs_dim) != CAC_OK) {
            fprintf(stderr, "auv_reactive: reset failed: %s\n", cac_last_error());
            cac_env_destroy(env);
            return 1;
        }
        do {
            a[0] = command(o, goal_gain, beam_gain, near);
            if (cac_env_step(env, a, 1, o, obs_dim, &info) != CAC_OK) {
                fprintf(stderr, "auv_reactive: step failed: %s\n", cac_last_error());
                cac_env_destroy(env);
                return 1;
            }
            ++steps;
        } while (!info.terminated && !info.truncated);
        if (info.collided) {
            ++collisions;
        } else if (info.goal_reached) {
            ++goals;
            goal_steps += steps;
        } else {
            ++timeouts;
        }
    }
    printf(
        "auv_reactive (goal gain %.2f, beam gain %.2f, near %.2f m), %llu episodes of seed %llu:"
        " success %.0f%%  collision %.0f%%  time limit %.0f%%  mean successful length %.0f\n",
        goal_gain, beam_gain, near, episodes, seed, 100.0 * goals / episodes,
        100.0 * collisions / episodes, 100.0 * timeouts / episodes,
        goals ? (double)goal_steps / goals : 0.0);
    cac_env_destroy(env);
    return 0;
}
