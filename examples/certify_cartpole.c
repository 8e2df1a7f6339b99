/* The safety runtime on a trained cart-pole, as a host would use it: certify the safety
 * critic for the delivered policy, calibrate what `certified` means, export the certificate
 * file, then check both on held-out Monte Carlo states over the whole track.
 *
 * Certification and calibration draw states over the whole track (|x| <= 2.4, |theta| <= 12
 * degrees, velocities up to +-V, --cover-velocity) and along the policy's trajectories from
 * them. The held-out check draws fresh states over the whole track with velocities up to
 * +-0.05, +-0.5 and +-V (when V is larger), runs the exported agent's deterministic policy 1000
 * steps from each, and compares the certificate with what happened: unsafe within the calibration
 * horizon, and the discounted safety return G / V_max that the certificate estimates.
 *
 * --grid-json FILE also writes the data of the paper's Fig. 4 (tools/plot.py grid): over a
 * grid of initial (x, theta) with the cart and pole at rest, each cell's mean certificate,
 * the share of its rollouts that stay safe for the calibration horizon, and their mean
 * discounted safety return G / V_max, from a few start states drawn inside the cell.
 */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cac/cac.h"
#include "example_util.h"
#include "rank_stats.h"

#define HORIZON 500 /* the calibration horizon: one cart-pole episode */

typedef struct settings {
    const char *agent_path, *certificate_path, *certify_options, *grid_path, *shield_options;
    unsigned long long certify_steps, seed;
    unsigned calibration_states, heldout_states, grid_cells, grid_rollouts;
    double epsilon, confidence, gamma, cover_velocity;
} settings;

/* What the progress callback keeps between calls: the fit phase's rate is measured from its
 * first report, since the stats' elapsed time includes the rollouts. */
/* P(X <= k), X ~ Binomial(n, p), and the one-sided upper Clopper-Pearson bound, for the
 * interval of the held-out false-certified rate. */
static double binomial_cdf(unsigned k, unsigned n, double p) {
    double sum = 0;
    unsigned i;
    if (k >= n) return 1;
    for (i = 0; i <= k; ++i)
        sum += exp(lgamma(n + 1.0) - lgamma(i + 1.0) - lgamma(n - i + 1.0) + i * log(p) +
                   (n - i) * log1p(-p));
    return sum;
}

static double upper_bound(unsigned k, unsigned n, double confidence) {
    double lo = n ? (double)k / n : 0, hi = 1;
    int i;
    if (n == 0 || k >= n) return 1;
    for (i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        if (binomial_cdf(k, n, mid) > 1 - confidence)
            lo = mid;
        else
            hi = mid;
    }
    return hi;
}

/* Held-out states: reset, certificate (from the exported agent, compared with the full one
 * bit for bit), then 1000 steps of the policy. */
static int heldout(const settings *st, cac_agent *full, cac_agent *exported, double velocity,
                   unsigned long long seed) {
    char options[128];
    const unsigned n = st->heldout_states;
    const double v_max = 1.0 / (1.0 - st->gamma), x_train = 0.8 * 2.4,
                 theta_train = 0.8 * 12 * 3.14159265358979323846 / 180;
    double *cert = calloc(n, sizeof *cert), bias = 0;
    int *stays = calloc(n, sizeof *stays), status = 1;
    unsigned i, certified = 0, certified_unsafe = 0, safe = 0, safe_certified = 0, in_range = 0,
                mismatches = 0;
    cac_env *env = NULL;
    snprintf(options, sizeof options, "reset_scale=1;reset_velocity=%g;max_steps=1000", velocity);
    if (!cert || !stays) goto done;
    if (check(cac_env_create("cartpole", options, seed, &env), "cac_env_create")) goto done;
    for (i = 0; i < n; ++i) {
        float obs[4], act;
        cac_safety s, s_full;
        cac_step_info info;
        double g = 0, discount = 1;
        int t, unsafe = 0;
        if (check(cac_env_reset(env, obs, 4), "cac_env_reset")) goto done;
        if (check(cac_query_safety(exported, obs, 4, NULL, 0, &s), "cac_query_safety")) goto done;
        if (check(cac_query_safety(full, obs, 4, NULL, 0, &s_full), "cac_query_safety")) goto done;
        if (memcmp(&s, &s_full, sizeof s) != 0) ++mismatches;
        const int in_training_range = fabs(obs[0]) <= x_train && fabs(obs[2]) <= theta_train;
        for (t = 1; t <= 1000; ++t) {
            if (check(cac_agent_act(exported, obs, 4, 1, &act, 1), "cac_agent_act")) goto done;
            if (check(cac_env_step(env, &act, 1, obs, 4, &info), "cac_env_step")) goto done;
            g += discount * info.r1;
            discount *= st->gamma;
            if (info.unsafe && t <= HORIZON) unsafe = 1;
            if (info.terminated || info.truncated) break;
        }
        cert[i] = s.certificate;
        stays[i] = !unsafe;
        safe += (unsigned)stays[i];
        if (s.certified) {
            ++certified;
            certified_unsafe += (unsigned)unsafe;
            safe_certified += (unsigned)!unsafe;
        }
        if (in_training_range) {
            ++in_range;
            bias += s.certificate - g / v_max;
        }
    }
    printf("held-out, velocities up to +-%g (%u states, seed %llu):\n", velocity, n, seed);
    printf(
        "  %u stay safe for %d steps; %u certified, %u of them unsafe: false-certified rate "
        "%.2f%% (95%% upper bound %.2f%%)\n",
        safe, HORIZON, certified, certified_unsafe,
        certified ? 100.0 * certified_unsafe / certified : 0.0,
        100.0 * upper_bound(certified_unsafe, certified, 0.95));
    printf(
        "  certified share of the states that stay safe %.1f%%; AUROC %.3f; "
        "mean certificate - G/V_max in the training range %+.4f (%u states)\n",
        safe ? 100.0 * safe_certified / safe : 0.0, auroc(cert, stays, n),
        in_range ? bias / in_range : 0.0, in_range);
    printf("  exported and full agent answered alike on %u of %u states\n", n - mismatches, n);
    status = mismatches != 0;
done:
    cac_env_destroy(env);
    free(cert);
    free(stays);
    return status;
}

/* ---- --grid-json: the data of Fig. 4 ---------------------------------------------------- */

/* Writes `text` as a JSON string (quotes, backslashes and control characters escaped). */
static void json_string(FILE *f, const char *text) {
    fputc('"', f);
    for (; *text; ++text) {
        const unsigned char c = (unsigned char)*text;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

/* rows x cols numbers as a JSON array of rows. */
static void json_matrix(FILE *f, const char *name, const double *v, unsigned rows, unsigned cols) {
    unsigned i, j;
    fprintf(f, ",\n\"%s\":[", name);
    for (i = 0; i < rows; ++i) {
        fputs(i ? ",\n  [" : "\n  [", f);
        for (j = 0; j < cols; ++j) fprintf(f, "%s%.6g", j ? "," : "", v[i * cols + j]);
        fputc(']', f);
    }
    fputc(']', f);
}

static void json_edges(FILE *f, const char *name, double lo, double hi, unsigned n) {
    unsigned k;
    fprintf(f, ",\n\"%s\":[", name);
    for (k = 0; k <= n; ++k) fprintf(f, "%s%.9g", k ? "," : "", lo + (hi - lo) * k / n);
    fputc(']', f);
}

/* Over cells x cells of initial (x, theta) in [-2.4, 2.4] x [-12, 12] degrees, at rest: each
 * cell's start states are drawn uniformly inside it (the dynamics and the policy are
 * deterministic, so repeats of one state would only repeat its outcome), placed with
 * cac_env_set_state, and rolled 1000 steps as the held-out states are. Rows of the matrices
 * are theta, columns x. Written to PATH.tmp and renamed. */
static int grid(const settings *st, cac_agent *agent, const char *path) {
    const unsigned n = st->grid_cells, k = st->grid_rollouts;
    const double x_max = 2.4, theta_max = 12 * 3.14159265358979323846 / 180,
                 v_max = 1.0 / (1.0 - st->gamma);
    double *cert = calloc((size_t)n * n, sizeof *cert), *safe = calloc((size_t)n * n, sizeof *safe),
           *ret = calloc((size_t)n * n, sizeof *ret),
           *certified = calloc((size_t)n * n, sizeof *certified);
    double state[64], t0 = now_seconds(), last_line = t0;
    char *tmp = malloc(strlen(path) + 5);
    size_t state_len = 0;
    unsigned long long rng = st->seed + 300;
    unsigned row, col, r;
    int status = 1, write_error;
    cac_env *env = NULL;
    cac_calibration cal;
    FILE *f = NULL;
    if (!cert || !safe || !ret || !certified || !tmp) {
        fprintf(stderr, "--grid-json: out of memory\n");
        goto done;
    }
    sprintf(tmp, "%s.tmp", path);
    if (check(cac_agent_calibration(agent, &cal), "cac_agent_calibration")) goto done;
    if (check(cac_env_create("cartpole", "max_steps=1000", st->seed + 300, &env), "cac_env_create"))
        goto done;
    for (row = 0; row < n; ++row) {
        for (col = 0; col < n; ++col) {
            const size_t cell = (size_t)row * n + col;
            for (r = 0; r < k; ++r) {
                float obs[4], act;
                cac_safety s;
                cac_step_info info;
                double g = 0, discount = 1, u[2];
                int t, unsafe = 0, d;
                for (d = 0; d < 2; ++d) { /* uniform in (0, 1), never on a cell's edge */
                    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
                    u[d] = ((double)(rng >> 40) + 0.5) / 16777216.0;
                }
                if (check(cac_env_reset(env, obs, 4), "cac_env_reset")) goto done;
                if (check(cac_env_get_state(env, state, sizeof state / sizeof *state, &state_len),
                          "cac_env_get_state"))
                    goto done;
                /* the cart-pole's own values follow the 12 common ones: x, v, theta, omega */
                state[12] = -x_max + 2 * x_max * (col + u[0]) / n;
                state[13] = 0;
                state[14] = -theta_max + 2 * theta_max * (row + u[1]) / n;
                state[15] = 0;
                if (check(cac_env_set_state(env, state, state_len, obs, 4), "cac_env_set_state"))
                    goto done;
                if (check(cac_query_safety(agent, obs, 4, NULL, 0, &s), "cac_query_safety"))
                    goto done;
                for (t = 1; t <= 1000; ++t) {
                    if (check(cac_agent_act(agent, obs, 4, 1, &act, 1), "cac_agent_act")) goto done;
                    if (check(cac_env_step(env, &act, 1, obs, 4, &info), "cac_env_step")) goto done;
                    g += discount * info.r1;
                    discount *= st->gamma;
                    if (info.unsafe && t <= HORIZON) unsafe = 1;
                    if (info.terminated || info.truncated) break;
                }
                cert[cell] += s.certificate / k;
                certified[cell] += (double)s.certified / k;
                safe[cell] += (double)!unsafe / k;
                ret[cell] += g / v_max / k;
            }
        }
        /* A line every 5 s at most, so that a short grid prints none. */
        if (now_seconds() - last_line >= 5 && row + 1 < n) {
            const double dt = now_seconds() - t0, rate = dt > 0 ? (row + 1.0) * n * k / dt : 0;
            printf("  grid: row %u/%u, %.0f rollouts/s, ETA %.0f s\n", row + 1, n, rate,
                   rate > 0 ? (double)(n - row - 1) * n * k / rate : 0.0);
            fflush(stdout);
            last_line = now_seconds();
        }
    }
    if (!(f = fopen(tmp, "w"))) {
        fprintf(stderr, "--grid-json: cannot create %s\n", tmp);
        goto done;
    }
    fputs("{\"figure\":\"cartpole_grid\",\"agent\":", f);
    json_string(f, st->agent_path);
    fprintf(f,
            ",\n\"rows\":\"theta\",\"columns\":\"x\",\"velocities\":0,\"cells\":%u,"
            "\"rollouts_per_cell\":%u,\"horizon\":%d,\"rollout_steps\":1000,\"gamma\":%.9g,"
            "\"seed\":%llu,\"threshold\":%.9g,\"epsilon\":%.9g,\"x_threshold\":%.9g,"
            "\"theta_threshold\":%.9g",
            n, k, HORIZON, st->gamma, st->seed + 300, cal.threshold, cal.epsilon, x_max, theta_max);
    json_edges(f, "x_edges", -x_max, x_max, n);
    json_edges(f, "theta_edges", -theta_max, theta_max, n);
    json_matrix(f, "certificate", cert, n, n);
    json_matrix(f, "certified", certified, n, n);
    json_matrix(f, "safe_rate", safe, n, n);
    json_matrix(f, "discounted_return", ret, n, n);
    fputs("}\n", f);
    write_error = ferror(f);
    if (fclose(f) || write_error) {
        f = NULL;
        fprintf(stderr, "--grid-json: cannot write %s\n", tmp);
        goto done;
    }
    f = NULL;
    if (rename(tmp, path)) {
        fprintf(stderr, "--grid-json: cannot rename %s to %s\n", tmp, path);
        goto done;
    }
    printf("grid: %u x %u cells of (x, theta) at rest, %u rollouts each: wrote %s (%.1f s)\n", n, n,
           k, path, now_seconds() - t0);
    status = 0;
done:
    if (f) fclose(f);
    if (status && tmp) remove(tmp);
    cac_env_destroy(env);
    free(cert);
    free(safe);
    free(ret);
    free(certified);
    free(tmp);
    return status;
}

static void usage(FILE *f, const char *argv0) {
    fprintf(
        f,
        "usage: %s [options] AGENT_FILE\n"
        "  --certificate PATH       exported certificate file (default cartpole_certificate.cac)\n"
        "  --certify-steps N        rollout steps of cac_certify (default 10000000)\n"
        "  --certify-options TEXT   options of cac_certify (default: its defaults)\n"
        "  --calibration-states N   states of cac_calibrate (default 6000)\n"
        "  --heldout N              held-out states per velocity range (default 3000)\n"
        "  --epsilon E              risk level of `certified` (default 0.01)\n"
        "  --confidence C           confidence of the bound (default 0.95)\n"
        "  --seed N                 base seed of the environments (default 7)\n"
        "  --gamma G                the agent's discount (default 0.99)\n"
        "  --cover-velocity V       certification and calibration start states have cart and\n"
        "                           pole velocities up to +-V (default 2.5; see\n"
        "                           docs/safety-runtime.md)\n"
        "  --shield-options TEXT    live agent options saved with the agent and the certificate\n"
        "                           for cac_shield (default shield_gate=state;\n"
        "                           shield_margin=0.006; \"\" keeps the agent's)\n"
        "  --grid-json FILE         also write the certificate, Monte Carlo safe rate and\n"
        "                           discounted safety return over a grid of initial (x, theta)\n"
        "                           as JSON (tools/plot.py grid)\n"
        "  --grid N                 cells per side of that grid (default 12)\n"
        "  --grid-rollouts K        start states drawn in each cell (default 4)\n"
        "  --help                   this text\n"
        "AGENT_FILE is certified, calibrated and saved again in place. Whole numbers take a\n"
        "k or M suffix (10M = 10000000).\n",
        argv0);
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"certificate", required_argument, 0, 'o'},
                                             {"certify-steps", required_argument, 0, 's'},
                                             {"certify-options", required_argument, 0, 'O'},
                                             {"calibration-states", required_argument, 0, 'c'},
                                             {"heldout", required_argument, 0, 'H'},
                                             {"epsilon", required_argument, 0, 'e'},
                                             {"confidence", required_argument, 0, 'C'},
                                             {"seed", required_argument, 0, 'S'},
                                             {"gamma", required_argument, 0, 'g'},
                                             {"cover-velocity", required_argument, 0, 'V'},
                                             {"shield-options", required_argument, 0, 'G'},
                                             {"grid-json", required_argument, 0, 'J'},
                                             {"grid", required_argument, 0, 'n'},
                                             {"grid-rollouts", required_argument, 0, 'k'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    settings st = {.certificate_path = "cartpole_certificate.cac",
                   .shield_options = "shield_gate=state;shield_margin=0.006",
                   .certify_steps = 10000000,
                   .seed = 7,
                   .calibration_states = 6000,
                   .heldout_states = 3000,
                   .grid_cells = 12,
                   .grid_rollouts = 4,
                   .epsilon = 0.01,
                   .confidence = 0.95,
                   .gamma = 0.99,
                   .cover_velocity = 2.5};
    cac_agent *agent = NULL, *exported = NULL;
    cac_env *env = NULL;
    cac_calibration cal;
    char eps_option[64], cover_options[96];
    certify_clock timing = certify_clock_start(500000);
    const char *prog = "certify_cartpole";
    double start = now_seconds();
    int opt, ok = 1, status = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 'o':
                st.certificate_path = optarg;
                break;
            case 'O':
                st.certify_options = optarg;
                break;
            case 's':
                ok = parse_count(prog, "certify-steps", optarg, 1000, 1000000000000ULL,
                                 &st.certify_steps);
                break;
            case 'c':
                ok = parse_count_u(prog, "calibration-states", optarg, 100, 1000000,
                                   &st.calibration_states);
                break;
            case 'H':
                ok = parse_count_u(prog, "heldout", optarg, 10, 10000000, &st.heldout_states);
                break;
            case 'e':
                ok = parse_real(prog, "epsilon", optarg, 0, 1, &st.epsilon);
                break;
            case 'C':
                ok = parse_real(prog, "confidence", optarg, 0.5, 0.9999, &st.confidence);
                break;
            case 'S':
                ok = parse_count(prog, "seed", optarg, 0, ~0ULL, &st.seed);
                break;
            case 'g':
                ok = parse_real(prog, "gamma", optarg, 0.5, 0.9999, &st.gamma);
                break;
            case 'V':
                ok = parse_real(prog, "cover-velocity", optarg, 0, 100, &st.cover_velocity);
                break;
            case 'G':
                st.shield_options = optarg;
                break;
            case 'J':
                st.grid_path = optarg;
                break;
            case 'n':
                ok = parse_count_u(prog, "grid", optarg, 1, 200, &st.grid_cells);
                break;
            case 'k':
                ok = parse_count_u(prog, "grid-rollouts", optarg, 1, 10000, &st.grid_rollouts);
                break;
            case 'h':
                usage(stdout, argv[0]);
                return 0;
            default:
                usage(stderr, argv[0]);
                return EXIT_USAGE;
        }
        if (!ok) return EXIT_USAGE;
    }
    if (optind + 1 != argc) {
        usage(stderr, argv[0]);
        return EXIT_USAGE;
    }
    st.agent_path = argv[optind];
    if (make_parent_dirs(prog, st.certificate_path) ||
        (st.grid_path && make_parent_dirs(prog, st.grid_path)))
        return 1;
    timing.start = start;
    if (check(cac_agent_load(st.agent_path, &agent), "cac_agent_load")) return 1;
    /* The shield's setting travels with the file, so a host that loads the certificate
     * shields as measured (docs/safety-runtime.md). Set first: a bad text stops the program
     * before the certification, and no shield key changes what certify or calibrate do. */
    if (st.shield_options[0] && cac_agent_set_options(agent, st.shield_options) != CAC_OK) {
        fprintf(stderr, "%s: --shield-options: %s\n", prog, cac_last_error());
        cac_agent_destroy(agent);
        return EXIT_USAGE;
    }

    /* Certification and calibration see the whole track, and velocities up to +-V. */
    snprintf(cover_options, sizeof cover_options, "reset_scale=1;reset_velocity=%.17g",
             st.cover_velocity);
    if (check(cac_env_create("cartpole", cover_options, st.seed, &env), "cac_env_create"))
        goto done;
    printf("certifying %s: %llu rollout steps over the whole track, velocities up to +-%g\n",
           st.agent_path, st.certify_steps, st.cover_velocity);
    if (check(cac_certify(agent, env, st.certify_steps, st.certify_options, certify_progress,
                          &timing),
              "cac_certify"))
        goto done;
    snprintf(eps_option, sizeof eps_option, "epsilon=%.17g", st.epsilon);
    if (check(cac_agent_set_options(agent, eps_option), "cac_agent_set_options")) goto done;
    cac_env_destroy(env);
    env = NULL;
    if (check(cac_env_create("cartpole", cover_options, st.seed + 1, &env), "cac_env_create"))
        goto done;
    if (check(cac_calibrate(agent, env, st.calibration_states, HORIZON, st.confidence, &cal),
              "cac_calibrate"))
        goto done;
    printf(
        "calibrated on %u states (%u unsafe within %u steps): threshold %.6f certifies %u, "
        "%u of them unsafe; P(unsafe | certified) <= %.4f at %.0f%% confidence (epsilon "
        "%g); AUROC %.3f (%.1f s)\n",
        cal.states, cal.unsafe, cal.horizon, cal.threshold, cal.certified, cal.certified_unsafe,
        cal.risk_bound, 100 * cal.confidence, cal.epsilon, cal.auroc, now_seconds() - start);
    if (check(cac_agent_save(agent, st.agent_path), "cac_agent_save")) goto done;
    if (check(cac_agent_export(agent, st.certificate_path), "cac_agent_export")) goto done;
    if (check(cac_agent_load(st.certificate_path, &exported), "cac_agent_load (certificate)"))
        goto done;
    printf("saved %s and exported %s (shield options: %s)\n", st.agent_path, st.certificate_path,
           st.shield_options[0] ? st.shield_options : "the agent's");
    printf(
        "what `certified` promises: from states drawn like the calibration states, the "
        "policy leaves the track within %u steps with probability at most %g (confidence "
        "%g)\n",
        cal.horizon, cal.epsilon, cal.confidence);
    if (heldout(&st, agent, exported, 0.05, st.seed + 100)) goto done;
    if (heldout(&st, agent, exported, 0.5, st.seed + 200)) goto done;
    if (st.cover_velocity > 0.5 && heldout(&st, agent, exported, st.cover_velocity, st.seed + 400))
        goto done;
    if (st.grid_path && grid(&st, exported, st.grid_path)) goto done;
    printf("certification, calibration and the held-out check took %.1f s\n",
           now_seconds() - start);
    status = 0;
done:
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    cac_agent_destroy(exported);
    return status;
}
