/*
 * Table I through the C API as a host that sets nothing would run it: an agent made with
 * the options given (none by default) on the built-in cartpole, stage 1 for S steps, then
 * stage 2, evaluated after stage 1, at the middle of stage 2 and at its end. The policy is
 * the last one: no snapshot is selected. One CSV line per evaluation goes to stdout:
 *
 *   seed,stage1_steps,phase,stage2_steps,safe_rate,goal_rate,mean_length,
 *   mean_initial_certificate,check_backtracks,check_rejected,gate_tests,gate_rejections,seconds
 *
 *   table1_defaults --seed N --stage1 STEPS [--stage2 STEPS] [--episodes K]
 *                   [--options "key=value;..."] [--eval-seed E]
 *                   [--checkpoint FILE [--checkpoint-every C]] [--eval-every N]
 *                                                                   (--help: the defaults)
 *
 * Evaluation episodes come from an environment seeded E (default seed + 1000), apart from
 * the training environment's seed. experiments/table1_defaults.sh runs the grid over seeds
 * and rows.
 *
 * --eval-every N adds a line `stage2_at` every N steps of stage 2, besides the middle and the
 * end. N, half of the stage-2 budget and C below must be multiples of 1000, the agent's
 * progress_every, which --options must then leave at its default. It evaluates from the
 * progress callback with the deterministic policy, which draws none of the agent's random
 * numbers, so the run trains the same bits.
 *
 * With --checkpoint the agent is saved to FILE (atomically) every C environment steps and
 * before each of the three phases' evaluations, and a run started with an existing FILE
 * continues from it, printing only the lines still to come. FILE.run records the arguments
 * that shape the training and the phases' lines (seed, budgets, episodes, evaluation seed,
 * options); a run with other ones refuses FILE. Each chunk is a cac_train call, which starts
 * a fresh episode, so a run with checkpoints is not the run without them. The environment's
 * state is not in the file: a resumed run trains on an environment seeded seed * 1000003 +
 * the steps done, so it does not replay the episodes it trained on. A run stopped just after
 * a phase's evaluation prints its line again when resumed, with the same figures (the file
 * holds the agent it evaluated); one stopped between the save and the line prints the line
 * it missed. A `stage2_at` line comes before its chunk's save: a run stopped after it trains
 * that chunk again and prints the line anew. `seconds` counts from the start of the process.
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"

typedef struct config {
    unsigned long long seed, stage1, stage2, eval_seed, checkpoint_every, eval_every;
    unsigned episodes;
    const char *options, *checkpoint;
    int eval_seed_set;
} config;

/* The evaluations, in order: after `steps` environment steps in all, of `stage`. */
typedef struct phase {
    const char *name;
    int stage;
    unsigned long long steps, stage2_done;
} phase;

static void usage(FILE *to) {
    fprintf(to,
            "usage: table1_defaults --seed N --stage1 STEPS [options]\n"
            "  --seed N          seed of the agent and the training environment (required)\n"
            "  --stage1 STEPS    stage-1 environment steps (required)\n"
            "  --stage2 STEPS    stage-2 environment steps (default 200000)\n"
            "  --episodes K      evaluation episodes (default 100)\n"
            "  --options TEXT    agent options (default: the library's defaults)\n"
            "  --eval-seed E     seed of the evaluation environment (default seed + 1000)\n"
            "  --checkpoint FILE save the agent to FILE as it goes; continue from it if it\n"
            "                    exists (default: no checkpoint)\n"
            "  --checkpoint-every C  environment steps between saves (default 10000)\n"
            "  --eval-every N    also evaluate every N steps of stage 2, N a multiple of 1000\n"
            "                    (default 0: at the middle and the end only)\n"
            "  --help            this text\n"
            "Whole numbers take a k or M suffix (10k = 10000).\n");
}

/* The agent's progress_every unless --options changes it. */
enum { kProgressEvery = 1000 };

/* 1 when the arguments are good, 0 after a message (bad usage), -1 for --help. */
static int parse_args(int argc, char **argv, config *c) {
    static const struct option longs[] = {{"seed", required_argument, NULL, 's'},
                                          {"stage1", required_argument, NULL, '1'},
                                          {"stage2", required_argument, NULL, '2'},
                                          {"episodes", required_argument, NULL, 'e'},
                                          {"options", required_argument, NULL, 'o'},
                                          {"eval-seed", required_argument, NULL, 'v'},
                                          {"checkpoint", required_argument, NULL, 'c'},
                                          {"checkpoint-every", required_argument, NULL, 'C'},
                                          {"eval-every", required_argument, NULL, 'E'},
                                          {"help", no_argument, NULL, 'h'},
                                          {NULL, 0, NULL, 0}};
    const char *prog = "table1_defaults";
    const unsigned long long kMaxSteps = 1000000000000ULL;
    int have_seed = 0, have_stage1 = 0, opt;
    c->stage2 = 200000;
    c->episodes = 100;
    c->options = NULL;
    c->checkpoint = NULL;
    c->checkpoint_every = 10000;
    c->eval_every = 0;
    c->eval_seed_set = 0;
    while ((opt = getopt_long(argc, argv, "h", longs, NULL)) != -1) {
        int ok = 1;
        switch (opt) {
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &c->seed), have_seed = 1;
                break;
            case '1':
                ok = parse_count(prog, "stage1", optarg, 0, kMaxSteps, &c->stage1), have_stage1 = 1;
                break;
            case '2':
                ok = parse_count(prog, "stage2", optarg, 0, kMaxSteps, &c->stage2);
                break;
            case 'e':
                ok = parse_count_u(prog, "episodes", optarg, 1, 99999, &c->episodes);
                break;
            case 'o':
                c->options = optarg;
                break;
            case 'v':
                ok = parse_count(prog, "eval-seed", optarg, 0, ~0ULL, &c->eval_seed);
                c->eval_seed_set = 1;
                break;
            case 'c':
                c->checkpoint = optarg;
                break;
            case 'C':
                ok = parse_count(prog, "checkpoint-every", optarg, 1, kMaxSteps,
                                 &c->checkpoint_every);
                break;
            case 'E':
                ok = parse_count(prog, "eval-every", optarg, 0, kMaxSteps, &c->eval_every);
                break;
            case 'h':
                usage(stdout);
                return -1;
            default:
                usage(stderr);
                return 0;
        }
        if (!ok) return 0;
    }
    if (optind != argc || !have_seed || !have_stage1) {
        if (optind == argc) fprintf(stderr, "%s: --seed and --stage1 are required\n", prog);
        usage(stderr);
        return 0;
    }
    if (!c->eval_seed_set) c->eval_seed = c->seed + 1000;
    /* The progress callback sees every 1000th step of a cac_train call (progress_every's
     * default): the curve's steps are there only if every call starts on one. */
    if (c->eval_every % kProgressEvery != 0 ||
        (c->eval_every && ((c->stage2 / 2) % kProgressEvery != 0 ||
                           (c->checkpoint && c->checkpoint_every % kProgressEvery != 0)))) {
        fprintf(stderr,
                "%s: --eval-every: N, half of --stage2 and --checkpoint-every must be multiples "
                "of %d\n",
                prog, kProgressEvery);
        return 0;
    }
    return 1;
}

static int report(cac_agent *agent, const config *c, const char *phase,
                  unsigned long long stage2_done, double started) {
    cac_env *eval = NULL;
    cac_eval_result r;
    cac_train_stats s;
    if (check(cac_env_create("cartpole", NULL, c->eval_seed, &eval), "cac_env_create")) return 1;
    const int failed = check(cac_evaluate(agent, eval, c->episodes, &r), "cac_evaluate") ||
                       check(cac_agent_stats_sized(agent, &s, sizeof s), "cac_agent_stats");
    cac_env_destroy(eval);
    if (failed) return 1;
    printf("%llu,%llu,%s,%llu,%.4f,%.4f,%.1f,%.4f,%llu,%llu,%llu,%llu,%.0f\n", c->seed, c->stage1,
           phase, stage2_done, r.safe_rate, r.goal_rate, r.mean_length, r.mean_initial_certificate,
           (unsigned long long)s.check_backtracks, (unsigned long long)s.check_rejected,
           (unsigned long long)s.gate_tests, (unsigned long long)s.gate_rejections,
           now_seconds() - started);
    fflush(stdout);
    return 0;
}

/* What a checkpoint was written for, kept beside it in FILE.run: a file continued by another
 * run would mix two runs' lines under one name. */
static void run_identity(const config *c, char *out, size_t cap) {
    snprintf(out, cap, "seed=%llu stage1=%llu stage2=%llu episodes=%u eval_seed=%llu options=%s\n",
             c->seed, c->stage1, c->stage2, c->episodes, c->eval_seed,
             c->options ? c->options : "(none)");
}

/* The agent to continue: FILE's if there is one and it was written by this run, else a new
 * one (FILE.run written before any training). */
static int start_agent(const config *c, cac_agent **agent) {
    char sidecar[4096], want[8192], have[8192];
    if (!c->checkpoint)
        return check(cac_agent_create(4, 1, c->options, c->seed, agent), "cac_agent_create");
    if ((size_t)snprintf(sidecar, sizeof sidecar, "%s.run", c->checkpoint) >= sizeof sidecar) {
        fprintf(stderr, "table1_defaults: --checkpoint: path too long\n");
        return 1;
    }
    run_identity(c, want, sizeof want);
    if (!file_exists(c->checkpoint))
        return check(cac_agent_create(4, 1, c->options, c->seed, agent), "cac_agent_create") ||
               write_atomic("table1_defaults", sidecar, want);
    if (!read_small_file(sidecar, have, sizeof have) || strcmp(have, want) != 0) {
        fprintf(stderr,
                "table1_defaults: --checkpoint: %s was not written by this run (%s %s; this run: "
                "%.*s); remove both files to start over\n",
                c->checkpoint, sidecar, file_exists(sidecar) ? "describes another" : "is missing",
                (int)strlen(want) - 1, want);
        return 1;
    }
    return check(cac_agent_load(c->checkpoint, agent), "loading the checkpoint");
}

static int save_checkpoint(const config *c, const cac_agent *agent) {
    return c->checkpoint && check(cac_agent_save(agent, c->checkpoint), "saving the checkpoint");
}

/* What the progress callback needs for --eval-every. */
typedef struct curve {
    cac_agent *agent;
    const config *c;
    double started;
    int failed;
} curve;

/* Evaluates every --eval-every steps of stage 2, apart from the middle and the end, which
 * their phases report. */
static int on_progress(void *user, const cac_train_stats *s) {
    curve *cv = (curve *)user;
    const config *c = cv->c;
    if (s->env_steps <= c->stage1) return 0;
    const unsigned long long into = s->env_steps - c->stage1;
    if (into % c->eval_every != 0 || into == c->stage2 / 2 || into == c->stage2) return 0;
    cv->failed = report(cv->agent, c, "stage2_at", into, cv->started);
    return cv->failed;
}

/* Trains to each phase's step count in chunks of at most --checkpoint-every (one chunk
 * without --checkpoint), saving after each, and reports the phases not yet reported. Each
 * phase makes at least one cac_train call, of 0 steps if need be, as the runs without
 * checkpoints always did: the first resolves the environment's defaults before stage 1's
 * evaluation. */
static int run(const config *c, cac_agent *agent, double started) {
    const unsigned long long half = c->stage2 / 2;
    const phase phases[] = {{"stage1", 1, c->stage1, 0},
                            {"stage2_mid", 2, c->stage1 + half, half},
                            {"stage2_end", 2, c->stage1 + c->stage2, c->stage2}};
    cac_train_stats st;
    if (check(cac_agent_stats_sized(agent, &st, sizeof st), "cac_agent_stats")) return 1;
    const int resumed = st.env_steps > 0;
    if (resumed)
        fprintf(stderr, "table1_defaults: resuming from %s at %llu steps\n", c->checkpoint,
                (unsigned long long)st.env_steps);
    cac_env *env = NULL;
    const unsigned long long env_seed = resumed ? c->seed * 1000003ULL + st.env_steps : c->seed;
    if (check(cac_env_create("cartpole", NULL, env_seed, &env), "cac_env_create")) return 1;
    int rc = 1;
    curve cv = {agent, c, started, 0};
    for (size_t k = 0; k < sizeof phases / sizeof phases[0]; ++k) {
        const phase *ph = &phases[k];
        /* A resumed run has reported every phase its checkpoint got past. */
        if (st.env_steps > ph->steps) continue;
        do {
            unsigned long long chunk = ph->steps - st.env_steps;
            if (c->checkpoint && chunk > c->checkpoint_every) chunk = c->checkpoint_every;
            const int curve_on = c->eval_every > 0 && ph->stage == 2;
            if (check(cac_train(agent, env, ph->stage, chunk, curve_on ? on_progress : NULL, &cv),
                      "cac_train") ||
                cv.failed || save_checkpoint(c, agent) ||
                check(cac_agent_stats_sized(agent, &st, sizeof st), "cac_agent_stats"))
                goto done;
        } while (st.env_steps < ph->steps);
        if (report(agent, c, ph->name, ph->stage2_done, started)) goto done;
    }
    rc = 0;
done:
    cac_env_destroy(env);
    return rc;
}

int main(int argc, char **argv) {
    config c;
    const int args = parse_args(argc, argv, &c);
    if (args <= 0) return args < 0 ? 0 : EXIT_USAGE;
    if (cac_version() / 100 != CAC_VERSION_NUMBER / 100) {
        fprintf(stderr, "table1_defaults: built for cac %d.%d, runs with %s\n", CAC_VERSION_MAJOR,
                CAC_VERSION_MINOR, cac_version_string());
        return 1;
    }
    const double started = now_seconds();
    cac_agent *agent = NULL;
    const int rc = start_agent(&c, &agent) || run(&c, agent, started);
    cac_agent_destroy(agent);
    return rc;
}
