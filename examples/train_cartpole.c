/* The main job: train a certified cart-pole with CAC, stage 1 (safety) then stage 2
 * (drive the cart to x = 2 under the safety restriction), evaluate each stage over 100
 * episodes on a separately seeded environment, and save the agent.
 *
 * usage: train_cartpole [--stage1 STEPS] [--stage2 STEPS] [--seed N] [--out PATH]
 *                       [--options "key=value;..."] [--episodes N] [--quiet]
 *                       [--load PATH]   (continue from a saved agent; --stage1 0 skips it)
 *                       [--mid-eval]    (also evaluate halfway through stage 2, as Table I)
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cac/cac.h"

/* The cart-pole defaults of this example: small networks suit a 4-dimensional state; the
 * pole angle (radians, within +-0.21) is scaled up to the range of the other inputs; an
 * unsafe ending costs the navigation critic as much as standing at the far wall forever
 * ((-2.4 - 2)^2 = 19.4 is the largest Lyapunov value in the safe set), so that leaving the
 * track next to the target never looks cheaper than staying on it; and stage 2 moves the
 * actor at a third of stage 1's rate: at 3e-4 the carts of seeds 1-3 ended 0%, 0% and 37% at
 * the target (100% safe), at 1e-4 17%, 100% and 100% (100% safe). */
static const char *kDefaultOptions =
    "actor_hidden=64,64;critic_hidden=64,64;obs_scale=1,1,10,1;unsafe_terminal_lyapunov=20;"
    "lr_actor_stage2=1e-4";

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct progress_state {
    int stage;
    double start;
    int quiet;
} progress_state;

static int on_progress(void *user, const cac_train_stats *s) {
    progress_state *p = (progress_state *)user;
    if (!p->quiet && (s->env_steps % 10000 == 0)) {
        printf(
            "  stage %d  step %7llu  episodes %5llu  recent safe %5.1f%%  R1 %7.1f  R2 %8.1f"
            "  Q1 loss %.4f  alpha %.4f  proj %llu/%llu  %.0fs\n",
            p->stage, (unsigned long long)s->env_steps, (unsigned long long)s->episodes,
            100.0 * s->recent_safe_rate, s->recent_return_safety, s->recent_return_navigation,
            s->critic_loss_safety, s->alpha, (unsigned long long)s->restrict_projected,
            (unsigned long long)(s->restrict_projected + s->restrict_unconstrained +
                                 s->restrict_fallback),
            now_seconds() - p->start);
        fflush(stdout);
    }
    return 0;
}

static int check(cac_status s, const char *what) {
    if (s != CAC_OK) {
        fprintf(stderr, "%s failed: %s (%s)\n", what, cac_status_string(s), cac_last_error());
        return 1;
    }
    return 0;
}

static int evaluate(cac_agent *agent, unsigned long long seed, unsigned episodes,
                    const char *label) {
    cac_env *env = NULL;
    cac_eval_result r;
    if (check(cac_env_create("cartpole", NULL, seed, &env), "cac_env_create")) return 1;
    if (check(cac_evaluate(agent, env, episodes, &r), "cac_evaluate")) {
        cac_env_destroy(env);
        return 1;
    }
    printf(
        "%s: safe rate %.1f%%, target rate %.1f%%, mean initial certificate %.3f, "
        "mean length %.1f (%u episodes, eval seed %llu)\n",
        label, 100.0 * r.safe_rate, 100.0 * r.goal_rate, r.mean_initial_certificate, r.mean_length,
        r.episodes, seed);
    fflush(stdout);
    cac_env_destroy(env);
    return 0;
}

int main(int argc, char **argv) {
    unsigned long long stage1 = 50000, stage2 = 200000, seed = 1;
    unsigned episodes = 100;
    const char *out = "cartpole_agent.cac";
    const char *options = kDefaultOptions;
    const char *load = NULL;
    int quiet = 0, mid_eval = 0, i;
    cac_env *env = NULL;
    cac_agent *agent = NULL;
    progress_state p;
    for (i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--stage1") && i + 1 < argc)
            stage1 = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--stage2") && i + 1 < argc)
            stage2 = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc)
            seed = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else if (!strcmp(argv[i], "--options") && i + 1 < argc)
            options = argv[++i];
        else if (!strcmp(argv[i], "--episodes") && i + 1 < argc)
            episodes = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--load") && i + 1 < argc)
            load = argv[++i];
        else if (!strcmp(argv[i], "--quiet"))
            quiet = 1;
        else if (!strcmp(argv[i], "--mid-eval"))
            mid_eval = 1;
        else {
            fprintf(
                stderr,
                "usage: %s [--stage1 STEPS] [--stage2 STEPS] [--seed N] [--out PATH]\n"
                "          [--options \"key=value;...\"] [--episodes N] [--quiet] [--load PATH]\n"
                "          [--mid-eval]\n",
                argv[0]);
            return 2;
        }
    }
    printf(
        "cac %s: CAC on cartpole, seed %llu, stage 1 %llu steps, stage 2 %llu steps\n"
        "agent options: %s\n",
        cac_version_string(), seed, stage1, stage2, options);
    if (check(cac_env_create("cartpole", NULL, seed, &env), "cac_env_create")) return 1;
    if (load) {
        if (check(cac_agent_load(load, &agent), "cac_agent_load")) goto fail;
        printf("continuing from %s\n", load);
    } else if (check(cac_agent_create(4, 1, options, seed, &agent), "cac_agent_create")) {
        goto fail;
    }

    p.quiet = quiet;
    p.start = now_seconds();
    p.stage = 1;
    if (stage1 > 0) {
        if (check(cac_train(agent, env, 1, stage1, on_progress, &p), "cac_train stage 1"))
            goto fail;
        if (evaluate(agent, seed + 1000, episodes, "after stage 1")) goto fail;
    }
    if (stage2 > 0) {
        unsigned long long first = mid_eval ? stage2 / 2 : stage2;
        char label[64];
        p.stage = 2;
        if (check(cac_train(agent, env, 2, first, on_progress, &p), "cac_train stage 2")) goto fail;
        if (mid_eval) {
            snprintf(label, sizeof label, "after %llu stage-2 steps", first);
            if (evaluate(agent, seed + 1000, episodes, label)) goto fail;
            if (check(cac_train(agent, env, 2, stage2 - first, on_progress, &p),
                      "cac_train stage 2"))
                goto fail;
        }
        if (evaluate(agent, seed + 1000, episodes, "after stage 2")) goto fail;
    }
    if (check(cac_agent_save(agent, out), "cac_agent_save")) goto fail;
    printf("saved %s (%.0f s in all)\n", out, now_seconds() - p.start);
    cac_agent_destroy(agent);
    cac_env_destroy(env);
    return 0;
fail:
    cac_agent_destroy(agent);
    cac_env_destroy(env);
    return 1;
}
