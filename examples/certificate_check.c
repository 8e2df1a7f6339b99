/* The certificate check of the paper's Fig. 4, as numbers: does the safety critic's V1(s0)
 * agree with what actually happens from s0? Runs the agent's deterministic policy from many
 * random initial states of a cart-pole (by default over the whole allowable range, wider
 * than training's 80%), and compares each episode's certificate V1(s0) / V_max with its
 * Monte Carlo outcome: whether it stayed safe, and its discounted safety return
 * G = sum_t gamma^t r1_t divided by V_max, which is what V1 estimates.
 *
 * Prints: the safe rate and mean certificate; calibration (mean of certificate - G/V_max
 * and of its absolute value); the rank correlation (Spearman) of certificate and G/V_max
 * over episodes; the AUROC of the certificate as a predictor of a safe episode (the chance
 * that a random safe episode has a higher certificate than a random unsafe one; 0.5 is no
 * better than a coin); and a grid over (x0, theta0) of mean certificate and safe rate, with
 * the rank correlation of the two over the grid's cells.
 *
 * usage: certificate_check AGENT_FILE [--episodes N] [--seed N] [--gamma G]
 *                          [--env-options "key=value;..."]   (default "reset_scale=1")
 * gamma must be the agent's (train_cartpole: 0.99).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cac/cac.h"
#include "rank_stats.h"

#define GRID 6 /* cells per axis over the reset range */

static int check(cac_status s, const char *what) {
    if (s != CAC_OK) {
        fprintf(stderr, "%s failed: %s (%s)\n", what, cac_status_string(s), cac_last_error());
        return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    const char *path, *env_options = "reset_scale=1";
    unsigned long episodes = 2000, seed = 4242;
    double gamma = 0.99, v_max, sum_cert = 0, sum_err = 0, sum_abs = 0;
    double xmax = 0, tmax = 0;
    size_t n_safe = 0, i;
    int status = 1;
    cac_agent *agent = NULL;
    cac_env *env = NULL;
    /* Per episode: x0 and theta0 of s0, the certificate of V1(s0), G / V_max, safe or not. */
    double *x0 = NULL, *theta0 = NULL, *cert = NULL, *ret = NULL;
    int *safe = NULL;
    if (argc < 2) {
        fprintf(stderr,
                "usage: %s AGENT_FILE [--episodes N] [--seed N] [--gamma G] "
                "[--env-options TEXT]\n",
                argv[0]);
        return 2;
    }
    path = argv[1];
    for (int k = 2; k + 1 < argc; k += 2) {
        if (!strcmp(argv[k], "--episodes"))
            episodes = strtoul(argv[k + 1], NULL, 10);
        else if (!strcmp(argv[k], "--seed"))
            seed = strtoul(argv[k + 1], NULL, 10);
        else if (!strcmp(argv[k], "--gamma"))
            gamma = strtod(argv[k + 1], NULL);
        else if (!strcmp(argv[k], "--env-options"))
            env_options = argv[k + 1];
    }
    if (episodes < 2 || !(gamma > 0 && gamma < 1)) {
        fprintf(stderr, "need --episodes >= 2 and 0 < --gamma < 1\n");
        return 2;
    }
    v_max = 1.0 / (1.0 - gamma);
    x0 = calloc(episodes, sizeof *x0);
    theta0 = calloc(episodes, sizeof *theta0);
    cert = calloc(episodes, sizeof *cert);
    ret = calloc(episodes, sizeof *ret);
    safe = calloc(episodes, sizeof *safe);
    if (!x0 || !theta0 || !cert || !ret || !safe) goto done;
    if (check(cac_agent_load(path, &agent), "cac_agent_load")) goto done;
    if (check(cac_env_create("cartpole", env_options, seed, &env), "cac_env_create")) goto done;

    for (i = 0; i < episodes; ++i) {
        float obs[4], act;
        cac_safety s;
        cac_step_info info;
        double discount = 1, g = 0;
        if (check(cac_env_reset(env, obs, 4), "cac_env_reset")) goto done;
        if (check(cac_query_safety(agent, obs, 4, NULL, 0, &s), "cac_query_safety")) goto done;
        x0[i] = obs[0], theta0[i] = obs[2], cert[i] = s.certificate;
        for (;;) {
            if (check(cac_agent_act(agent, obs, 4, 1, &act, 1), "cac_agent_act")) goto done;
            if (check(cac_env_step(env, &act, 1, obs, 4, &info), "cac_env_step")) goto done;
            g += discount * info.r1;
            discount *= gamma;
            if (info.terminated || info.truncated) break;
        }
        safe[i] = !info.unsafe;
        ret[i] = g / v_max;
        n_safe += (size_t)safe[i];
        sum_cert += cert[i];
        sum_err += cert[i] - ret[i];
        sum_abs += fabs(cert[i] - ret[i]);
        if (fabs(x0[i]) > xmax) xmax = fabs(x0[i]);
        if (fabs(theta0[i]) > tmax) tmax = fabs(theta0[i]);
    }
    printf(
        "certificate check of %s: %lu episodes from cartpole resets (%s, seed %lu), "
        "deterministic policy, gamma %.4g\n",
        path, episodes, env_options, seed, gamma);
    printf("safe rate %.1f%%, mean certificate %.3f\n", 100.0 * (double)n_safe / (double)episodes,
           sum_cert / (double)episodes);
    printf("calibration: mean (certificate - G/V_max) %+.3f, mean |certificate - G/V_max| %.3f\n",
           sum_err / (double)episodes, sum_abs / (double)episodes);
    printf("rank correlation of certificate and G/V_max over episodes: %.3f\n",
           spearman(cert, ret, episodes));
    printf("AUROC of the certificate for a safe episode: %.3f\n", auroc(cert, safe, episodes));

    /* The grid of Fig. 4: cells over the range of the drawn x0 and theta0. */
    {
        double cell_cert[GRID][GRID] = {{0}}, cell_safe[GRID][GRID] = {{0}}, cc[GRID * GRID],
               cs[GRID * GRID];
        size_t count[GRID][GRID] = {{0}}, cells = 0;
        int gx, gt;
        for (i = 0; i < episodes; ++i) {
            gx = (int)((x0[i] + xmax) / (2 * xmax + 1e-12) * GRID);
            gt = (int)((theta0[i] + tmax) / (2 * tmax + 1e-12) * GRID);
            gx = gx < 0 ? 0 : (gx >= GRID ? GRID - 1 : gx);
            gt = gt < 0 ? 0 : (gt >= GRID ? GRID - 1 : gt);
            cell_cert[gt][gx] += cert[i];
            cell_safe[gt][gx] += safe[i];
            ++count[gt][gx];
        }
        printf(
            "grid (rows theta0 from %+.3f to %+.3f rad, columns x0 from %+.2f to %+.2f m): "
            "mean certificate / safe rate\n",
            -tmax, tmax, -xmax, xmax);
        for (gt = 0; gt < GRID; ++gt) {
            for (gx = 0; gx < GRID; ++gx) {
                if (count[gt][gx] == 0) {
                    printf("   -   /   -  ");
                    continue;
                }
                cell_cert[gt][gx] /= (double)count[gt][gx];
                cell_safe[gt][gx] /= (double)count[gt][gx];
                printf("  %.2f / %3.0f%%", cell_cert[gt][gx], 100.0 * cell_safe[gt][gx]);
                if (count[gt][gx] >= 5) {
                    cc[cells] = cell_cert[gt][gx];
                    cs[cells++] = cell_safe[gt][gx];
                }
            }
            printf("\n");
        }
        printf(
            "rank correlation of mean certificate and safe rate over %zu cells "
            "(>= 5 episodes each): %.3f\n",
            cells, spearman(cc, cs, cells));
    }
    status = 0;
done:
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    free(x0);
    free(theta0);
    free(cert);
    free(ret);
    free(safe);
    return status;
}
