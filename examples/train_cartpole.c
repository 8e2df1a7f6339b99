/* The main job: train a certified cart-pole with CAC, stage 1 (safety) then stage 2
 * (drive the cart to x = 2 under the safety restriction), evaluate each stage over 100
 * episodes on a separately seeded environment, and save the agent. `train_cartpole --help`
 * lists the options and their defaults.
 *
 * Stage 2 keeps a snapshot every STEPS steps and evaluates it on a validation environment
 * (seed + 2000, apart from the evaluation seed + 1000); the job delivers the snapshot that
 * is safest there, then closest to the target, the later one on ties. It prints the last
 * policy's evaluation too: the cart's resting point follows small changes of the policy, so
 * the last policy may have drifted from the target that an earlier one held.
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cac/cac.h"
#include "example_util.h"

/* The cart-pole defaults of this example: small networks suit a 4-dimensional state; the
 * pole angle (radians, within +-0.21) is scaled up to the range of the other inputs; an
 * unsafe ending costs the navigation critic as much as standing at the far wall forever
 * ((-2.4 - 2)^2 = 19.4 is the largest Lyapunov value in the safe set), so that leaving the
 * track next to the target never looks cheaper than staying on it; the navigation rewards
 * see |x - 2| = sqrt(l) (lyapunov_power=0.5), whose cost does not flatten out next to the
 * target as (x - 2)^2 does; and the stage-2 actor rate starts at 3e-4 and decays to 0 over
 * stage 2 (set in main). Seeds 1-4 with the snapshot selection below: docs/experiments/README.md.
 */
static const char *kDefaultOptions =
    "actor_hidden=64,64;critic_hidden=64,64;obs_scale=1,1,10,1;unsafe_terminal_lyapunov=20;"
    "lyapunov_power=0.5;lr_actor_stage2=3e-4";

typedef struct progress_state {
    int stage;
    double start;
    int quiet;
    FILE *metrics; /* --metrics: one CSV row per progress call, or NULL */
} progress_state;

static int on_progress(void *user, const cac_train_stats *s) {
    progress_state *p = (progress_state *)user;
    if (p->metrics) write_metrics(p->metrics, p->stage, s, now_seconds() - p->start);
    if (!p->quiet && (s->env_steps % 10000 == 0)) {
        /* Rate and time left of this cac_train call, from its own counters. */
        const double rate = s->elapsed_seconds > 0 ? (double)s->call_steps / s->elapsed_seconds : 0;
        const double eta = rate > 0 ? (double)(s->call_steps_total - s->call_steps) / rate : 0;
        printf(
            "  stage %d  step %7llu  episodes %5llu  recent safe %5.1f%%  R1 %7.1f  R2 %8.1f"
            "  Q1 loss %.4f  alpha %.4f  proj %llu/%llu  %.0f steps/s  ETA %.0fs  %.0fs\n",
            p->stage, (unsigned long long)s->env_steps, (unsigned long long)s->episodes,
            100.0 * s->recent_safe_rate, s->recent_return_safety, s->recent_return_navigation,
            s->critic_loss_safety, s->alpha, (unsigned long long)s->restrict_projected,
            (unsigned long long)(s->restrict_projected + s->restrict_unconstrained +
                                 s->restrict_fallback),
            rate, eta, now_seconds() - p->start);
        fflush(stdout);
    }
    return 0;
}

/* Evaluates over `episodes` episodes of an environment seeded with `seed`; prints the result
 * under `label` unless it is NULL; stores it in *out if out is not NULL. */
static int evaluate(cac_agent *agent, unsigned long long seed, unsigned episodes, const char *label,
                    cac_eval_result *out) {
    cac_env *env = NULL;
    cac_eval_result r;
    if (check(cac_env_create("cartpole", NULL, seed, &env), "cac_env_create")) return 1;
    if (check(cac_evaluate(agent, env, episodes, &r), "cac_evaluate")) {
        cac_env_destroy(env);
        return 1;
    }
    if (label) {
        printf(
            "%s: safe rate %.1f%%, target rate %.1f%%, mean initial certificate %.3f, "
            "mean length %.1f (%u episodes, eval seed %llu)\n",
            label, 100.0 * r.safe_rate, 100.0 * r.goal_rate, r.mean_initial_certificate,
            r.mean_length, r.episodes, seed);
        fflush(stdout);
    }
    if (out) *out = r;
    cac_env_destroy(env);
    return 0;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: train_cartpole [options]\n"
            "  --stage1 STEPS        stage-1 (safety) environment steps (default 50000;\n"
            "                        0 skips stage 1, e.g. with --load)\n"
            "  --stage2 STEPS        stage-2 (target) environment steps (default 200000)\n"
            "  --seed N              seed of the agent and the training environment (default 1);\n"
            "                        evaluation uses seed + 1000, validation seed + 2000\n"
            "  --episodes N          evaluation and validation episodes (default 100)\n"
            "  --out PATH            the delivered agent (default cartpole_agent.cac)\n"
            "  --options TEXT        agent options (default: this example's, see the source)\n"
            "  --load PATH           continue from a saved agent instead of a new one\n"
            "  --select-every STEPS  validate a stage-2 snapshot this often and deliver the best\n"
            "                        (default 20000; 0: deliver the last policy)\n"
            "  --mid-eval            also evaluate halfway through stage 2 (as Table I)\n"
            "  --metrics PATH        CSV, one row per progress call of both stages\n"
            "  --quiet               no progress lines\n"
            "  --help                this text\n"
            "STEPS and N take a k or M suffix (50k = 50000).\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"stage1", required_argument, 0, '1'},
                                             {"stage2", required_argument, 0, '2'},
                                             {"seed", required_argument, 0, 's'},
                                             {"out", required_argument, 0, 'o'},
                                             {"options", required_argument, 0, 'O'},
                                             {"episodes", required_argument, 0, 'e'},
                                             {"load", required_argument, 0, 'l'},
                                             {"select-every", required_argument, 0, 'S'},
                                             {"metrics", required_argument, 0, 'm'},
                                             {"quiet", no_argument, 0, 'q'},
                                             {"mid-eval", no_argument, 0, 'M'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *prog = "train_cartpole";
    unsigned long long stage1 = 50000, stage2 = 200000, seed = 1, select_every = 20000;
    unsigned episodes = 100;
    const char *out = "cartpole_agent.cac";
    const char *options = kDefaultOptions;
    const char *load = NULL;
    int quiet = 0, mid_eval = 0, opt, ok = 1;
    const char *metrics_path = NULL;
    cac_env *env = NULL;
    cac_agent *agent = NULL;
    progress_state p = {0, 0.0, 0, NULL};
    char best_path[4096];
    int have_snapshot = 0; /* best_path exists and must not outlive the run */
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case '1':
                ok = parse_count(prog, "stage1", optarg, 0, 1000000000000ULL, &stage1);
                break;
            case '2':
                ok = parse_count(prog, "stage2", optarg, 0, 1000000000000ULL, &stage2);
                break;
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'e':
                ok = parse_count_u(prog, "episodes", optarg, 1, 1000000, &episodes);
                break;
            case 'S':
                ok = parse_count(prog, "select-every", optarg, 0, 1000000000000ULL, &select_every);
                break;
            case 'o':
                out = optarg;
                break;
            case 'O':
                options = optarg;
                break;
            case 'l':
                load = optarg;
                break;
            case 'm':
                metrics_path = optarg;
                break;
            case 'q':
                quiet = 1;
                break;
            case 'M':
                mid_eval = 1;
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
        fprintf(stderr, "%s: unexpected argument '%s'\n", prog, argv[optind]);
        usage(stderr);
        return EXIT_USAGE;
    }
    /* The folders of the files it writes, before any training that a failed save would lose. */
    if (make_parent_dirs(prog, out) || (metrics_path && make_parent_dirs(prog, metrics_path)))
        return 1;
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

    snprintf(best_path, sizeof best_path, "%s.snapshot", out);
    p.quiet = quiet;
    p.start = now_seconds();
    p.metrics = NULL;
    if (metrics_path) {
        p.metrics = open_metrics(prog, metrics_path, "w");
        if (!p.metrics) goto fail;
    }
    p.stage = 1;
    if (stage1 > 0) {
        if (check(cac_train(agent, env, 1, stage1, on_progress, &p), "cac_train stage 1"))
            goto fail;
        if (evaluate(agent, seed + 1000, episodes, "after stage 1", NULL)) goto fail;
    }
    if (stage2 > 0) {
        unsigned long long done, chunk, best_step = 0;
        char label[64];
        cac_eval_result best;
        int stage_now = 1;
        memset(&best, 0, sizeof best);
        best.safe_rate = best.goal_rate = -1.0;
        /* The stage-2 actor rate decays to 0 over this run's stage-2 budget (one gradient step
         * per environment step, this example's updates_per_step; not when the options set the
         * decay, nor for a loaded agent, whose options are its own): the cart's resting point
         * follows small changes of the policy, and a policy still moving at full rate when
         * training stops leaves it wherever the last steps put it. */
        if (check(cac_agent_get_stage(agent, &stage_now), "cac_agent_get_stage")) goto fail;
        if (!load && stage_now == 1 && !strstr(options, "lr_actor_stage2_decay")) {
            char decay[64];
            snprintf(decay, sizeof decay, "lr_actor_stage2_decay=%llu", stage2);
            if (check(cac_agent_set_options(agent, decay), "cac_agent_set_options")) goto fail;
            printf("stage 2: %s\n", decay);
        }
        p.stage = 2;
        for (done = 0; done < stage2; done += chunk) {
            chunk = stage2 - done;
            if (select_every > 0 && chunk > select_every - done % select_every)
                chunk = select_every - done % select_every;
            if (mid_eval && done < stage2 / 2 && done + chunk > stage2 / 2)
                chunk = stage2 / 2 - done;
            if (check(cac_train(agent, env, 2, chunk, on_progress, &p), "cac_train stage 2"))
                goto fail;
            if (mid_eval && done + chunk == stage2 / 2) {
                snprintf(label, sizeof label, "after %llu stage-2 steps", stage2 / 2);
                if (evaluate(agent, seed + 1000, episodes, label, NULL)) goto fail;
            }
            if (select_every > 0 &&
                ((done + chunk) % select_every == 0 || done + chunk == stage2)) {
                cac_eval_result v;
                if (evaluate(agent, seed + 2000, episodes, NULL, &v)) goto fail;
                /* Safety first, then the target; a tie goes to the later snapshot. */
                if (v.safe_rate > best.safe_rate ||
                    (v.safe_rate == best.safe_rate && v.goal_rate >= best.goal_rate)) {
                    have_snapshot = 1;
                    if (check(cac_agent_save(agent, best_path), "cac_agent_save (snapshot)"))
                        goto fail;
                    best = v;
                    best_step = done + chunk;
                }
                if (!quiet)
                    printf("  stage-2 step %7llu: validation safe %5.1f%%, target %5.1f%%\n",
                           done + chunk, 100.0 * v.safe_rate, 100.0 * v.goal_rate);
            }
        }
        if (evaluate(agent, seed + 1000, episodes,
                     select_every > 0 ? "after stage 2 (last policy)" : "after stage 2", NULL))
            goto fail;
        if (select_every > 0) {
            cac_agent *selected = NULL;
            cac_eval_result v;
            if (check(cac_agent_load(best_path, &selected), "cac_agent_load (snapshot)")) goto fail;
            cac_agent_destroy(agent);
            agent = selected;
            remove(best_path);
            have_snapshot = 0;
            printf(
                "selected the stage-2 snapshot at step %llu (validation seed %llu: safe %.1f%%, "
                "target %.1f%%)\n",
                best_step, seed + 2000, 100.0 * best.safe_rate, 100.0 * best.goal_rate);
            /* The agent now in hand must be that snapshot: it scores the same again. */
            if (evaluate(agent, seed + 2000, episodes, NULL, &v)) goto fail;
            printf("delivered agent on validation seed %llu: safe %.1f%%, target %.1f%%\n",
                   seed + 2000, 100.0 * v.safe_rate, 100.0 * v.goal_rate);
            if (evaluate(agent, seed + 1000, episodes, "after stage 2 (selected snapshot)", NULL))
                goto fail;
        }
    }
    if (check(cac_agent_save(agent, out), "cac_agent_save")) goto fail;
    printf("saved %s (%.0f s in all)\n", out, now_seconds() - p.start);
    if (p.metrics) fclose(p.metrics);
    cac_agent_destroy(agent);
    cac_env_destroy(env);
    return 0;
fail:
    if (p.metrics) fclose(p.metrics);
    if (have_snapshot) remove(best_path);
    cac_agent_destroy(agent);
    cac_env_destroy(env);
    return 1;
}
