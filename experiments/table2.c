/*
 * The paper's Table II on auv_pool (docs/method.md): trains one variant and evaluates it, with
 * checkpoints as it goes, or assembles the table from the variants' results.
 *
 *   table2 --dir DIR --variant V [--steps N] [--seed S] [--eval-seed E] [--episodes K]
 *          [--checkpoint-every C] [--threads T] [--options "key=value;..."]
 *          [--env-options "key=value;..."] [--stage2-options "key=value;..."]
 *          [--validation-episodes K] [--validation-seed S] [--steps-per-update K]
 *   table2 --dir DIR --report
 *
 * Variants: stage1 (CAC stage 1: pi_safe, reported as "stage 1 only"), cac (stage 2 with the
 * restricted update, from stage1's final agent), unrestricted (stage 2 with e = g2, from the
 * same agent), to0.5 and to0.25 (plain SAC on x r1 + (1 - x) r2): the paper's five. Beside
 * them, from the same agent: cac_anchor, cac with restrict_anchor=10; cac_gate, cac with the
 * stage-2 gate of 200 episodes every 1000 steps counting collisions; cac_floor, cac_gate
 * with the gate's stage-1 floor; and cac_halve, cac_gate that halves a failed step twice
 * before putting the actor back (docs/stage2-step.md).
 * N is the budget in environment steps of the variant's own stage (default 100000); stage 2
 * starts from DIR/stage1.final.cac, so stage1 must be done first. Networks: the paper's
 * critics 3x256 and actor 2x256. Every C steps (default 20000) the agent is saved to
 * DIR/V.ckpt.cac (atomically); a rerun resumes from it (with a fresh episode: the
 * environment's state is not in the checkpoint). The result goes to DIR/V.result (one CSV
 * line, its last field the --env-options text), the agent to DIR/V.final.cac. A run records
 * its --env-options in DIR/V.env; a resume in other options, or a stage-2 variant in other
 * options than DIR/stage1's, is refused before anything changes. A stage-2 run records its
 * --stage2-options in DIR/V.stage2, and a resume in other ones is refused too (the checkpoint
 * keeps the options it began with).
 * --report writes DIR/table2.md and DIR/table2.csv from the results present.
 * Gradient steps: the agent takes one after every K-th environment step (steps_per_update=K,
 * --steps-per-update, default 4, set when stage 1 or a trade-off agent is created; the stage-2
 * variants keep stage 1's; --options may not name the key again). Simulating auv_pool costs
 * microseconds and a gradient step at these shapes about 10 ms, so the budget is compute: at
 * the same compute, four times the environment steps made every variant safer here
 * (docs/experiments/README.md). N counts environment steps.
 * --options apply when an agent is created (stage1, to0.5, to0.25); --stage2-options are set
 * on stage 1's agent after the variant's own (the stage-2 variants), from the keys that
 * cac_agent_set_options accepts, e.g. "safety_gradient=critic".
 *
 * Snapshot selection: after every checkpoint the agent is also evaluated on K episodes
 * (default 100; 0 turns selection off) of validation layouts (seed S, default 2001, apart from
 * the evaluation seed), and kept in DIR/V.best.cac when it does better there than every
 * earlier snapshot: stage 1 (safety alone) by fewer collisions, the others by more successes,
 * then fewer collisions; a tie goes to the later one. The result line then also has the
 * selected snapshot's step and its evaluation, on the same evaluation layouts as the final
 * agent. The evaluation layouts never take part in the choice. A resumed run re-validates
 * DIR/V.best.cac to know the score to beat, and the checkpoint it resumes from; a run that
 * starts over ignores a DIR/V.best.cac left by an earlier one. Selection covers the
 * checkpoints validated while it was on.
 *
 * DIR/V.metrics.csv gets one row per progress call (examples/example_util.h has the columns;
 * tools/plot.py curves draws it), each chunk's rows once its checkpoint is saved, so a
 * resumed run's curve holds each step once.
 *
 * DIR and the folders above it are created when missing. experiments/table2.sh runs all
 * five, two at a time, then the report. `table2 --help` lists the defaults.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, mkdir */
#include <getopt.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"
#include "cac/cac.h"

/* The result line keeps --env-options whole within its 1024 bytes. */
enum { kMaxEnvOptions = 512 };
/* DIR/V.stage2 keeps --stage2-options on one line. */
enum { kMaxStage2Options = 2048 };

static const char *kNetworks = "critic_hidden=256,256,256;actor_hidden=256,256";

typedef struct variant {
    const char *name, *label;
    int stage;                  /* 1 or 2 */
    const char *options;        /* added at creation (stage 1, trade-off) */
    const char *stage2_options; /* set on the loaded stage-1 agent */
    int safety_only;            /* trained for safety alone: snapshots chosen by collisions */
} variant;

static const variant kVariants[] = {
    {"to0.5", "T-O(0.5)", 1, "reward=tradeoff:0.5", NULL, 0},
    {"to0.25", "T-O(0.25)", 1, "reward=tradeoff:0.25", NULL, 0},
    {"stage1", "stage 1 only", 1, "", NULL, 1},
    {"unrestricted", "unrestricted", 2, NULL, "restrict=none", 0},
    {"cac", "CAC", 2, NULL, "restrict=zero", 0},
    /* Not the paper's: the soft pull toward stage 1's policy, measured beside CAC. */
    {"cac_anchor", "CAC + anchor 10", 2, NULL, "restrict=zero;restrict_anchor=10", 0},
    /* Not the paper's: a stage-2 actor that keeps fewer test episodes free of collisions than
     * the last accepted one is put back to it. Each checkpoint chunk is a training call of its
     * own, and the gate begins again with each call. */
    {"cac_gate", "CAC + gate", 2, NULL,
     "restrict=zero;stage2_gate=200;stage2_gate_every=1000;stage2_gate_failure=collision", 0},
    /* Not the paper's: cac_gate, and each call begins on stage 1's actor if that one keeps more
     * test episodes free of collisions than the actor the last call ended on. */
    {"cac_floor", "CAC + gate + floor", 2, NULL,
     "restrict=zero;stage2_gate=200;stage2_gate_every=1000;stage2_gate_failure=collision;"
     "stage2_gate_floor=stage1",
     0},
    /* Not the paper's: cac_gate, and an actor that fails is tried again at half and a quarter
     * of its step from the last accepted one before it is put back. */
    {"cac_halve", "CAC + gate + halving", 2, NULL,
     "restrict=zero;stage2_gate=200;stage2_gate_every=1000;stage2_gate_failure=collision;"
     "stage2_gate_backtracks=2",
     0},
};
enum { kNumVariants = sizeof kVariants / sizeof kVariants[0] };

typedef struct run_config {
    const char *dir, *variant, *options, *env_options, *stage2_options;
    unsigned long long steps, seed, eval_seed, checkpoint_every, validation_seed;
    unsigned episodes, threads, validation_episodes, steps_per_update;
    int report;
} run_config;

static void path_of(char *out, size_t cap, const char *dir, const char *name, const char *ext) {
    snprintf(out, cap, "%s/%s%s", dir, name, ext);
}

typedef struct progress_state {
    const char *name;
    int stage;
    unsigned long long offset; /* env steps of the agent before this variant's stage */
    unsigned long long first;  /* the variant's steps when this run (or resume) began */
    unsigned long long total;  /* the variant's budget, --steps */
    double started;
    FILE *metrics; /* DIR/V.metrics.part: this chunk's rows until its checkpoint is saved */
} progress_state;

static int on_progress(void *user, const cac_train_stats *s) {
    const progress_state *p = (const progress_state *)user;
    const unsigned long long done = s->env_steps - p->offset;
    const double elapsed = now_seconds() - p->started;
    const double rate = elapsed > 0 ? (double)(done - p->first) / elapsed : 0;
    const double eta = rate > 0 && p->total > done ? (double)(p->total - done) / rate : 0;
    printf(
        "[%s] %llu steps  %.0f s  %.0f steps/s  ETA %.0f s  episodes %llu  recent safe %.2f"
        "  return r1 %.1f  r2 %.1f  alpha %.4f  restrict %llu/%llu/%llu\n",
        p->name, done, elapsed, rate, eta, (unsigned long long)s->episodes, s->recent_safe_rate,
        s->recent_return_safety, s->recent_return_navigation, s->alpha,
        (unsigned long long)s->restrict_unconstrained, (unsigned long long)s->restrict_projected,
        (unsigned long long)s->restrict_fallback);
    fflush(stdout);
    if (p->metrics) write_metrics(p->metrics, p->stage, s, elapsed);
    return 0;
}

/* Moves the rows of the chunk whose checkpoint was just saved from PART to the end of
 * METRICS, so that after a resume the curve holds each step once: rows of a chunk that was
 * cut off are dropped with it (a resume starts PART anew). */
static int commit_metrics(FILE *part, const char *metrics_path) {
    char buf[8192];
    size_t n;
    FILE *out = open_metrics("table2", metrics_path, "a");
    int rc = out ? 0 : 1;
    if (!out) return 1;
    fflush(part);
    rewind(part);
    while ((n = fread(buf, 1, sizeof buf, part)) > 0)
        if (fwrite(buf, 1, n, out) != n) rc = 1;
    if (fclose(out) != 0 || ferror(part)) rc = 1;
    if (rc) fprintf(stderr, "table2: cannot append to %s\n", metrics_path);
    /* Empty it for the next chunk. */
    if (!freopen(NULL, "w+", part)) rc = 1;
    return rc;
}

/* ---- result lines ---- */

/* Splits off a result line's last field, the environment options, when the line has one
 * (14 or 21 fields): *env points into line, and line keeps the fields before it. A line of
 * a runner from before it recorded them has 13 or 20 fields: *env is then NULL (unknown). */
static void split_env_field(char *line, const char **env) {
    line[strcspn(line, "\r\n")] = 0;
    int fields = 1;
    for (const char *p = line; *p; ++p) fields += *p == ',';
    *env = NULL;
    if (fields != 14 && fields != 21) return;
    char *last = strrchr(line, ',');
    *last = 0;
    *env = last + 1;
}

/* The first line of the file at path, without its line break, into out ("" if the file is
 * empty); 0 when it cannot be opened. */
static int read_first_line(const char *path, char *out, size_t cap) {
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    if (!fgets(out, (int)cap, f)) out[0] = 0;
    fclose(f);
    out[strcspn(out, "\r\n")] = 0;
    return 1;
}

/* The --env-options of a variant's runs, as written: DIR/V.env (written when a run starts),
 * else the last field of DIR/V.result. Returns 0 when neither says. */
static int recorded_env(const run_config *c, const char *name, char *out, size_t cap) {
    char path[1024], line[1024];
    path_of(path, sizeof path, c->dir, name, ".env");
    if (read_first_line(path, out, cap)) return 1;
    path_of(path, sizeof path, c->dir, name, ".result");
    if (!read_first_line(path, line, sizeof line)) return 0;
    const char *env = NULL;
    split_env_field(line, &env);
    if (env) snprintf(out, cap, "%s", env);
    return env != NULL;
}

/* A run goes on in the environment it began in, and a stage-2 variant runs in its stage
 * 1's: --env-options must be, as written, what `name` recorded. */
static int check_env(const run_config *c, const char *name, const char *whose) {
    char env[1024];
    if (!recorded_env(c, name, env, sizeof env) || !strcmp(env, c->env_options)) return 0;
    fprintf(stderr, "table2: --env-options '%s' is not %s '%s' (%s/%s.env or .result)\n",
            c->env_options, whose, env, c->dir, name);
    return 1;
}

/* A stage-2 run resumed from its checkpoint keeps the options it began with (start_agent sets
 * --stage2-options only on a fresh stage 2): other ones than DIR/V.stage2 records are refused.
 * A checkpoint without that file (an older runner's) cannot tell and goes on. */
static int check_stage2_options(const run_config *c, const variant *v) {
    char path[1024], was[kMaxStage2Options + 2];
    path_of(path, sizeof path, c->dir, v->name, ".stage2");
    if (!read_first_line(path, was, sizeof was) || !strcmp(was, c->stage2_options)) return 0;
    fprintf(stderr, "table2: --stage2-options '%s' is not that of the run it resumes '%s' (%s)\n",
            c->stage2_options, was, path);
    return 1;
}

/* Records a run's text in DIR/V<ext> for the checks above and the aggregators. */
static int write_record(const run_config *c, const variant *v, const char *ext, const char *text) {
    char path[1024], line[kMaxStage2Options + 2]; /* the longer of the two texts */
    path_of(path, sizeof path, c->dir, v->name, ext);
    snprintf(line, sizeof line, "%s\n", text);
    return write_atomic("table2", path, line);
}

/* This run's --env-options in DIR/V.env and, for a stage-2 variant, its --stage2-options in
 * DIR/V.stage2. */
static int write_records(const run_config *c, const variant *v) {
    return write_record(c, v, ".env", c->env_options) ||
           (v->stage == 2 && write_record(c, v, ".stage2", c->stage2_options));
}

/* The agent to continue: the checkpoint if there is one, else a new agent (stage 1 and
 * trade-off) or stage 1's final agent switched to stage 2. *offset receives the env steps
 * the agent had before this variant's stage began. */
static int start_agent(const run_config *c, const variant *v, cac_agent **agent,
                       unsigned long long *offset) {
    char ckpt[1024], base[1024], options[2048];
    path_of(ckpt, sizeof ckpt, c->dir, v->name, ".ckpt.cac");
    path_of(base, sizeof base, c->dir, "stage1", ".final.cac");
    *offset = 0;
    if (v->stage == 2) {
        cac_agent *s1 = NULL;
        cac_train_stats st;
        if (check(cac_agent_load(base, &s1), "loading stage 1's final agent (run stage1 first)") ||
            check(cac_agent_stats(s1, &st), "cac_agent_stats")) {
            cac_agent_destroy(s1);
            return 1;
        }
        *offset = st.env_steps;
        if (file_exists(ckpt)) {
            cac_agent_destroy(s1);
            return check(cac_agent_load(ckpt, agent), "loading the checkpoint");
        }
        *agent = s1;
        return check(cac_agent_set_stage(s1, 2), "cac_agent_set_stage") ||
               check(cac_agent_set_options(s1, v->stage2_options), "cac_agent_set_options") ||
               check(cac_agent_set_options(s1, c->stage2_options), "--stage2-options");
    }
    if (file_exists(ckpt)) return check(cac_agent_load(ckpt, agent), "loading the checkpoint");
    snprintf(options, sizeof options, "%s;%s;threads=%u;steps_per_update=%u;%s", kNetworks,
             v->options, c->threads, c->steps_per_update, c->options);
    /* The environment's dimensions: env options such as previous_scan change them. */
    cac_env *probe = NULL;
    size_t obs_dim = 0, act_dim = 0;
    const int rc = check(cac_env_create("auv_pool", c->env_options, 0, &probe), "cac_env_create") ||
                   check(cac_env_dims(probe, &obs_dim, &act_dim), "cac_env_dims");
    cac_env_destroy(probe);
    return rc ||
           check(cac_agent_create(obs_dim, act_dim, options, c->seed, agent), "cac_agent_create");
}

/* ---- snapshot selection (see the top) ---- */

typedef struct selection {
    int have;
    cac_eval_result best; /* on the validation layouts */
} selection;

/* The agent over `episodes` episodes on the layouts of `seed`, deterministic actions. */
static int evaluate_on(const run_config *c, cac_agent *agent, unsigned long long seed,
                       unsigned episodes, cac_eval_result *out) {
    cac_env *env = NULL;
    const int rc = check(cac_env_create("auv_pool", c->env_options, seed, &env),
                         "cac_env_create (evaluation)") ||
                   check(cac_evaluate(agent, env, episodes, out), "cac_evaluate");
    cac_env_destroy(env);
    return rc;
}

static int validate(const run_config *c, cac_agent *agent, cac_eval_result *out) {
    return evaluate_on(c, agent, c->validation_seed, c->validation_episodes, out);
}

/* Whether r, a later snapshot, is to replace best: a tie goes to the later one. The rates
 * are counts over the same number of episodes, so equal means equal. */
static int replaces(const variant *v, const cac_eval_result *r, const cac_eval_result *best) {
    if (!v->safety_only && r->goal_rate != best->goal_rate) return r->goal_rate > best->goal_rate;
    return r->collision_rate <= best->collision_rate;
}

/* A resumed run scores the snapshot it kept again, so the next ones know what to beat. A run
 * that starts from the beginning ignores a snapshot left by an earlier run: its first
 * validation replaces it. */
static int resume_selection(const run_config *c, const variant *v, int resumed,
                            const char *best_path, selection *s) {
    s->have = 0;
    if (!c->validation_episodes || !resumed || !file_exists(best_path)) return 0;
    cac_agent *best = NULL;
    const int rc = check(cac_agent_load(best_path, &best), "loading the best snapshot") ||
                   validate(c, best, &s->best);
    cac_agent_destroy(best);
    s->have = !rc;
    if (s->have)
        printf("[%s] best snapshot so far: validation success %.1f%%  collision %.1f%%\n", v->name,
               100 * s->best.goal_rate, 100 * s->best.collision_rate);
    return rc;
}

/* Validates the agent after a checkpoint and keeps it in best_path if it does better. */
static int select_snapshot(const run_config *c, const variant *v, cac_agent *agent,
                           unsigned long long step, const char *best_path, selection *s) {
    if (!c->validation_episodes) return 0;
    cac_eval_result r;
    if (validate(c, agent, &r)) return 1;
    const int keep = !s->have || replaces(v, &r, &s->best);
    /* One decimal: 200 validation episodes move a rate in steps of half a percent. */
    printf("[%s] validation at %llu steps: success %.1f%%  collision %.1f%%%s\n", v->name, step,
           100 * r.goal_rate, 100 * r.collision_rate, keep ? "  (kept)" : "");
    fflush(stdout);
    if (!keep) return 0;
    if (check(cac_agent_save(agent, best_path), "saving the best snapshot")) return 1;
    s->have = 1;
    s->best = r;
    return 0;
}

/* The kept snapshot on the evaluation layouts, appended to the result line as
 * ",validation_seed,validation_episodes,selected_step,success,collision,safe,
 * mean_success_length". */
static int evaluate_selected(const run_config *c, const variant *v, const char *best_path,
                             unsigned long long offset, char *line, size_t cap) {
    cac_agent *best = NULL;
    cac_train_stats st;
    cac_eval_result r;
    const int rc = check(cac_agent_load(best_path, &best), "loading the best snapshot") ||
                   check(cac_agent_stats(best, &st), "cac_agent_stats") ||
                   evaluate_on(c, best, c->eval_seed, c->episodes, &r);
    if (!rc) {
        const unsigned long long step = st.env_steps - offset;
        const size_t n = strlen(line);
        snprintf(line + n, cap - n, ",%llu,%u,%llu,%.4f,%.4f,%.4f,%.1f", c->validation_seed,
                 c->validation_episodes, step, r.goal_rate, r.collision_rate, r.safe_rate,
                 r.mean_success_length);
        printf("[%s] selected snapshot (step %llu, %s): success %.0f%%  collision %.0f%%\n",
               v->name, step, best_path, 100 * r.goal_rate, 100 * r.collision_rate);
    }
    cac_agent_destroy(best);
    return rc;
}

static int run_variant(const run_config *c, const variant *v) {
    char ckpt[1024], final_path[1024], result_path[1024], best_path[1024], line[1024];
    char metrics_path[1024], part_path[1024];
    path_of(ckpt, sizeof ckpt, c->dir, v->name, ".ckpt.cac");
    path_of(metrics_path, sizeof metrics_path, c->dir, v->name, ".metrics.csv");
    path_of(part_path, sizeof part_path, c->dir, v->name, ".metrics.part");
    path_of(final_path, sizeof final_path, c->dir, v->name, ".final.cac");
    path_of(result_path, sizeof result_path, c->dir, v->name, ".result");
    path_of(best_path, sizeof best_path, c->dir, v->name, ".best.cac");
    if (file_exists(result_path)) {
        printf("[%s] already done (%s)\n", v->name, result_path);
        return 0;
    }
    cac_agent *agent = NULL;
    cac_env *env = NULL;
    unsigned long long offset = 0;
    int rc = 1;
    FILE *part = NULL;
    selection sel = {0};
    cac_train_stats st;
    /* Before anything changes: a resume or a stage 2 in another environment, or a resume in
     * other stage-2 options, is refused. */
    if ((v->stage == 2 && check_env(c, "stage1", "stage 1's")) ||
        (file_exists(ckpt) && check_env(c, v->name, "that of the run it resumes")) ||
        (file_exists(ckpt) && v->stage == 2 && check_stage2_options(c, v)) || write_records(c, v) ||
        start_agent(c, v, &agent, &offset) || check(cac_agent_stats(agent, &st), "cac_agent_stats"))
        goto done;
    const int resumed = st.env_steps > offset;
    /* A resumed run appends to its curve: other columns are refused before anything changes. */
    if (resumed && check_metrics_header("table2", metrics_path)) goto done;
    if (resumed)
        printf("[%s] resuming from %s at %llu steps\n", v->name, ckpt,
               (unsigned long long)(st.env_steps - offset));
    /* The checkpoint too is a candidate: a run stopped between saving it and validating it
     * would otherwise never score it (one scored before ties with itself). */
    if (resume_selection(c, v, resumed, best_path, &sel) ||
        (resumed && select_snapshot(c, v, agent, st.env_steps - offset, best_path, &sel)))
        goto done;
    /* Each run (or resumed run) gets its own episode seeds, so a resume does not replay the
     * layouts it already trained on. */
    if (check(cac_env_create("auv_pool", c->env_options, c->seed * 1000003ULL + st.env_steps, &env),
              "cac_env_create"))
        goto done;
    progress_state p = {v->name,  v->stage,      offset, st.env_steps - offset,
                        c->steps, now_seconds(), NULL};
    /* A run that starts over starts its curve over too. */
    if (!resumed) remove(metrics_path);
    p.metrics = part = fopen(part_path, "w+");
    if (!part) {
        fprintf(stderr, "table2: cannot write %s\n", part_path);
        goto done;
    }
    for (;;) {
        if (check(cac_agent_stats(agent, &st), "cac_agent_stats")) goto done;
        const unsigned long long done_steps = st.env_steps - offset;
        if (done_steps >= c->steps) break;
        unsigned long long chunk = c->steps - done_steps;
        if (chunk > c->checkpoint_every) chunk = c->checkpoint_every;
        if (check(cac_train(agent, env, v->stage, chunk, on_progress, &p), "cac_train") ||
            check(cac_agent_save(agent, ckpt), "saving the checkpoint") ||
            commit_metrics(p.metrics, metrics_path) ||
            select_snapshot(c, v, agent, done_steps + chunk, best_path, &sel))
            goto done;
    }
    const double train_seconds = now_seconds() - p.started;
    cac_eval_result r;
    if (evaluate_on(c, agent, c->eval_seed, c->episodes, &r) ||
        check(cac_agent_save(agent, final_path), "saving the final agent"))
        goto done;
    /* name,label,steps,seed,eval_seed,episodes,success,collision,safe,mean_success_length,
     * mean_length,initial_certificate,train_seconds_this_run[,the selected snapshot],
     * env_options */
    snprintf(line, sizeof line, "%s,%s,%llu,%llu,%llu,%u,%.4f,%.4f,%.4f,%.1f,%.1f,%.4f,%.0f",
             v->name, v->label, c->steps, c->seed, c->eval_seed, r.episodes, r.goal_rate,
             r.collision_rate, r.safe_rate, r.mean_success_length, r.mean_length,
             r.mean_initial_certificate, train_seconds);
    if (sel.have && evaluate_selected(c, v, best_path, offset, line, sizeof line)) goto done;
    const size_t n = strlen(line);
    snprintf(line + n, sizeof line - n, ",%s\n", c->env_options);
    if (write_atomic("table2", result_path, line)) goto done;
    printf("[%s] done: success %.0f%%  collision %.0f%%  mean successful length %.0f  (%.0f s)\n",
           v->name, 100 * r.goal_rate, 100 * r.collision_rate, r.mean_success_length,
           train_seconds);
    rc = 0;
done:
    if (part) {
        fclose(part);
        remove(part_path);
    }
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    return rc;
}

/* The mean length of the successful episodes, or n/a when there were none. */
static void format_length(char *out, size_t cap, double success, double length) {
    if (success > 0)
        snprintf(out, cap, "%.0f", length);
    else
        snprintf(out, cap, "n/a");
}

/* Appends printf-style text to buf (capacity cap, *n used); 1 when it did not fit. */
static int append(char *buf, size_t cap, size_t *n, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    const int k = vsnprintf(buf + *n, cap - *n, fmt, ap);
    va_end(ap);
    if (k < 0 || (size_t)k >= cap - *n) return 1;
    *n += (size_t)k;
    return 0;
}

/* Reads DIR/V.result for every variant present and writes table2.csv and table2.md. A result
 * line without the selected snapshot (selection off, or a file from before it) gets empty
 * fields in the CSV and "-" in the Markdown. */
static int report(const run_config *c) {
    char md[16384], csv[16384], path[1024];
    size_t nm = 0, nc = 0;
    int full = append(csv, sizeof csv, &nc,
                      "variant,label,steps,seed,eval_seed,episodes,success,collision,safe,"
                      "mean_success_length,mean_length,initial_certificate,train_seconds,"
                      "validation_seed,validation_episodes,selected_step,selected_success,"
                      "selected_collision,selected_safe,selected_mean_success_length,"
                      "env_options\n");
    full |= append(md, sizeof md, &nm,
                   "| variant | success | collision | length | selected at step | "
                   "success | collision | length | steps per stage | train seed | "
                   "eval seed | validation seed | episodes | env options |\n"
                   "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    int found = 0;
    for (int i = 0; i < kNumVariants; ++i) {
        path_of(path, sizeof path, c->dir, kVariants[i].name, ".result");
        FILE *f = fopen(path, "rb");
        if (!f) continue;
        char line[1024], name[64], label[64];
        unsigned long long steps, seed, eval_seed, vseed = 0, sel_step = 0;
        unsigned episodes, vepisodes = 0;
        double success, collision, safe, slen, mlen, cert, secs;
        double sel_success = 0, sel_collision = 0, sel_safe = 0, sel_slen = 0;
        int used = 0;
        const char *env = NULL;
        const int got = fgets(line, sizeof line, f) != NULL;
        if (got) split_env_field(line, &env);
        if (!env) env = "unknown";
        const int ok =
            got && sscanf(line, "%63[^,],%63[^,],%llu,%llu,%llu,%u,%lf,%lf,%lf,%lf,%lf,%lf,%lf%n",
                          name, label, &steps, &seed, &eval_seed, &episodes, &success, &collision,
                          &safe, &slen, &mlen, &cert, &secs, &used) == 13;
        fclose(f);
        if (!ok) {
            fprintf(stderr, "table2: %s is not a result line\n", path);
            return 1;
        }
        const int selected =
            sscanf(line + used, ",%llu,%u,%llu,%lf,%lf,%lf,%lf", &vseed, &vepisodes, &sel_step,
                   &sel_success, &sel_collision, &sel_safe, &sel_slen) == 7;
        ++found;
        full |= append(csv, sizeof csv, &nc, "%s%s,%s\n", line, selected ? "" : ",,,,,,,", env);
        char length[32], sel[160], vs[32];
        format_length(length, sizeof length, success, slen);
        if (selected) {
            char sel_length[32];
            format_length(sel_length, sizeof sel_length, sel_success, sel_slen);
            snprintf(sel, sizeof sel, "%llu | %.0f%% | %.0f%% | %s", sel_step, 100 * sel_success,
                     100 * sel_collision, sel_length);
            snprintf(vs, sizeof vs, "%llu (%u episodes)", vseed, vepisodes);
        } else {
            snprintf(sel, sizeof sel, "- | - | - | -");
            snprintf(vs, sizeof vs, "-");
        }
        full |= append(md, sizeof md, &nm,
                       "| %s | %.0f%% | %.0f%% | %s | %s | %llu | %llu | %llu | %s | %u | %s |\n",
                       label, 100 * success, 100 * collision, length, sel, steps, seed, eval_seed,
                       vs, episodes, *env ? env : "-");
    }
    if (!found) {
        fprintf(stderr, "table2: no results in %s\n", c->dir);
        return 1;
    }
    if (full) {
        fprintf(stderr, "table2: the report of %s does not fit its buffers\n", c->dir);
        return 1;
    }
    char md_path[1024], csv_path[1024];
    path_of(md_path, sizeof md_path, c->dir, "table2", ".md");
    path_of(csv_path, sizeof csv_path, c->dir, "table2", ".csv");
    if (write_atomic("table2", md_path, md) || write_atomic("table2", csv_path, csv)) return 1;
    fputs(md, stdout);
    return 0;
}

static void usage(FILE *to) {
    fprintf(
        to,
        "usage: table2 --dir DIR --variant V [options]\n"
        "       table2 --dir DIR --report\n"
        "  --dir DIR                  results folder, created if missing (required)\n"
        "  --variant V                the variant to train, from the list below\n"
        "  --report                   write DIR/table2.md and DIR/table2.csv from the results\n"
        "  --steps N                  environment steps of the variant's stage (default 100000)\n"
        "  --seed S                   training seed (default 1)\n"
        "  --eval-seed E              seed of the evaluation layouts (default 1001)\n"
        "  --episodes K               evaluation episodes (default 100)\n"
        "  --checkpoint-every C       steps between checkpoints (default 20000)\n"
        "  --validation-episodes K    episodes of each snapshot's validation (default 100;\n"
        "                             0: no snapshot selection)\n"
        "  --validation-seed S        seed of the validation layouts (default 2001)\n"
        "  --steps-per-update K       environment steps per gradient step (default 4)\n"
        "  --threads T                threads of a gradient step (default 1)\n"
        "  --options TEXT             agent options at creation (stage1, to0.5, to0.25)\n"
        "  --env-options TEXT         auv_pool options of every environment\n"
        "  --stage2-options TEXT      options set on stage 1's agent (stage-2 variants)\n"
        "  --help                     this text\n"
        "Whole numbers take a k or M suffix (100k = 100000).\n"
        "Variants (a stage-2 one continues DIR's stage1, which must have run first):\n");
    for (int i = 0; i < kNumVariants; ++i)
        fprintf(to, "  %-13s %-22s stage %d\n", kVariants[i].name, kVariants[i].label,
                kVariants[i].stage);
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"dir", required_argument, 0, 'd'},
                                             {"variant", required_argument, 0, 'v'},
                                             {"report", no_argument, 0, 'r'},
                                             {"options", required_argument, 0, 'o'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"stage2-options", required_argument, 0, '2'},
                                             {"steps", required_argument, 0, 'n'},
                                             {"seed", required_argument, 0, 's'},
                                             {"eval-seed", required_argument, 0, 'S'},
                                             {"episodes", required_argument, 0, 'e'},
                                             {"validation-seed", required_argument, 0, 'V'},
                                             {"validation-episodes", required_argument, 0, 'k'},
                                             {"checkpoint-every", required_argument, 0, 'c'},
                                             {"threads", required_argument, 0, 't'},
                                             {"steps-per-update", required_argument, 0, 'u'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *prog = "table2";
    run_config c = {.options = "",
                    .env_options = "",
                    .stage2_options = "",
                    .steps = 100000,
                    .seed = 1,
                    .eval_seed = 1001,
                    .checkpoint_every = 20000,
                    .validation_seed = 2001,
                    .episodes = 100,
                    .threads = 1,
                    .validation_episodes = 100,
                    .steps_per_update = 4};
    const unsigned long long kMaxSteps = 1000000000000ULL;
    int opt, ok = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'd':
                c.dir = optarg;
                break;
            case 'v':
                c.variant = optarg;
                break;
            case 'r':
                c.report = 1;
                break;
            case 'o':
                c.options = optarg;
                break;
            case 'E':
                c.env_options = optarg;
                /* The result line is CSV and keeps the text as its last field. */
                if (strpbrk(optarg, ",\r\n") || strlen(optarg) > kMaxEnvOptions) {
                    fprintf(stderr,
                            "%s: --env-options: at most %d characters, no commas or line "
                            "breaks (%s)\n",
                            prog, kMaxEnvOptions, optarg);
                    return EXIT_USAGE;
                }
                break;
            case '2':
                c.stage2_options = optarg;
                if (strpbrk(optarg, "\r\n") || strlen(optarg) > kMaxStage2Options) {
                    fprintf(stderr,
                            "%s: --stage2-options: at most %d characters, no line breaks (%s)\n",
                            prog, kMaxStage2Options, optarg);
                    return EXIT_USAGE;
                }
                break;
            case 'n':
                ok = parse_count(prog, "steps", optarg, 0, kMaxSteps, &c.steps);
                break;
            case 's':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &c.seed);
                break;
            case 'S':
                ok = parse_count(prog, "eval-seed", optarg, 0, ~0ULL, &c.eval_seed);
                break;
            case 'e':
                ok = parse_count_u(prog, "episodes", optarg, 1, 999999, &c.episodes);
                break;
            case 'V':
                ok = parse_count(prog, "validation-seed", optarg, 0, ~0ULL, &c.validation_seed);
                break;
            case 'k':
                ok = parse_count_u(prog, "validation-episodes", optarg, 0, 999999,
                                   &c.validation_episodes);
                break;
            case 'c':
                ok = parse_count(prog, "checkpoint-every", optarg, 1, kMaxSteps,
                                 &c.checkpoint_every);
                break;
            case 't':
                ok = parse_count_u(prog, "threads", optarg, 1, 64, &c.threads);
                break;
            case 'u':
                ok = parse_count_u(prog, "steps-per-update", optarg, 1, 1000, &c.steps_per_update);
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
    if (!c.dir || (!c.report && !c.variant)) {
        fprintf(stderr, "%s: --dir and one of --variant or --report are required\n", prog);
        usage(stderr);
        return EXIT_USAGE;
    }
    if (c.report) return report(&c);
    for (int i = 0; i < kNumVariants; ++i)
        if (!strcmp(c.variant, kVariants[i].name)) {
            /* Before any training: a checkpoint that cannot be written loses what led to it. */
            if (make_dirs(prog, c.dir)) return 1;
            printf(
                "table2 %s: variant %s, %llu steps, seed %llu, eval seed %llu, %u episodes, "
                "threads %u, steps per update %u (at creation), networks %s, options '%s', env "
                "options '%s', stage-2 options '%s'\n",
                cac_version_string(), c.variant, c.steps, c.seed, c.eval_seed, c.episodes,
                c.threads, c.steps_per_update, kNetworks, c.options, c.env_options,
                c.stage2_options);
            return run_variant(&c, &kVariants[i]);
        }
    fprintf(stderr, "%s: --variant: unknown variant '%s' (", prog, c.variant);
    for (int i = 0; i < kNumVariants; ++i)
        fprintf(stderr, "%s%s", i ? ", " : "", kVariants[i].name);
    fprintf(stderr, ")\n");
    return EXIT_USAGE;
}
