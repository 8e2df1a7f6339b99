/* Small helpers the programs of examples/, experiments/ and tools/ share (one copy, here):
 * a status check that prints the library's own message, a test for a file to continue from,
 * atomic writes and whole reads of small text files, a monotonic clock for progress lines,
 * the parsers of option values, and mkdir -p for the folders a program writes to.
 *
 * Every program parses its arguments with getopt_long, prints its usage with the defaults
 * on --help (exit 0), and exits 2 on bad usage: an unknown option, a missing value, or a
 * value these parsers reject, with a message that names the option. Whole numbers take an
 * optional k (x 1000) or M (x 1000000) suffix, so `--stage1 10k` is 10000 steps.
 *
 * Include it after defining _POSIX_C_SOURCE 200809L (or _GNU_SOURCE): mkdir and
 * clock_gettime are POSIX. C99 and C++. */
#ifndef CAC_EXAMPLE_UTIL_H
#define CAC_EXAMPLE_UTIL_H

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "cac/cac.h"

/* The exit status of bad usage. */
#define EXIT_USAGE 2

/* Prints "<what> failed: <status> (<message>)" and returns 1 when s is not CAC_OK. */
static inline int check(cac_status s, const char *what) {
    if (s != CAC_OK) {
        fprintf(stderr, "%s failed: %s (%s)\n", what, cac_status_string(s), cac_last_error());
        return 1;
    }
    return 0;
}

/* cac_agent_load, then the live options (NULL: none) set on the loaded agent, as the shield
 * programs' --options do. Returns 1, having printed why and left *agent NULL, on failure. */
static inline int load_with_options(const char *path, const char *options, cac_agent **agent) {
    if (check(cac_agent_load(path, agent), "cac_agent_load")) return 1;
    if (options && check(cac_agent_set_options(*agent, options), "cac_agent_set_options")) {
        cac_agent_destroy(*agent);
        *agent = NULL;
        return 1;
    }
    return 0;
}

/* The value of KEY (klen bytes) in a "k=v;k=v" list: its start, *vlen its length; NULL if
 * the list has no such key. */
static inline const char *spec_value(const char *list, const char *key, size_t klen, size_t *vlen) {
    for (const char *p = list; *p;) {
        const size_t n = strcspn(p, ";");
        if (n > klen && p[klen] == '=' && !strncmp(p, key, klen)) {
            *vlen = n - klen - 1;
            return p + klen + 1;
        }
        p += n + (p[n] == ';');
    }
    return NULL;
}

/* Prints the pairs of `from` that `other` lacks or gives another value (agent_side: `from` is
 * the agent's, printed "k=v (here w)"; else only the keys the agent lacks, "no k (here w)"),
 * continuing a list of `differ` items; returns the new count. */
static inline int spec_differences(const char *program, const char *from, const char *other,
                                   int agent_side, int differ) {
    for (const char *p = from; *p;) {
        const size_t n = strcspn(p, ";"), k = strcspn(p, "=");
        size_t vl = 0;
        const char *v = k < n ? spec_value(other, p, k, &vl) : NULL;
        const int same = v && vl == n - k - 1 && !strncmp(v, p + k + 1, vl);
        if (k < n && !same && (agent_side || !v)) {
            if (differ++)
                fputs(", ", stderr);
            else
                fprintf(stderr, "%s: warning: the agent was trained in ", program);
            if (agent_side)
                fprintf(stderr, "%.*s (here %.*s)", (int)n, p, (int)(v ? vl : 4), v ? v : "none");
            else
                fprintf(stderr, "no %.*s (here %.*s)", (int)k, p, (int)(n - k - 1), p + k + 1);
        }
        p += n + (p[n] == ';');
    }
    return differ;
}

/* cac_agent_trained_env or cac_env_spec (get) as a new string, NULL if the call fails. */
static inline char *spec_text(cac_status (*get)(const void *, char *, size_t, size_t *),
                              const void *handle) {
    size_t need = 0;
    char *text = NULL;
    if (get(handle, NULL, 0, &need) != CAC_ERR_BUFFER_TOO_SMALL) return NULL;
    if (!(text = (char *)malloc(need))) return NULL;
    if (get(handle, text, need, NULL) != CAC_OK) {
        free(text);
        return NULL;
    }
    return text;
}

static inline cac_status agent_env_text(const void *h, char *b, size_t c, size_t *w) {
    return cac_agent_trained_env((const cac_agent *)h, b, c, w);
}

static inline cac_status env_spec_text(const void *h, char *b, size_t c, size_t *w) {
    return cac_env_spec((const cac_env *)h, b, c, w);
}

/* Warns on stderr when the agent last trained (or had its critic fit) in another environment
 * than env: its certificate then speaks of that one. Names each option that differs
 * (cac_agent_trained_env against cac_env_spec); returns how many, 0 when the agent does not
 * say (a file of a library before 0.3). */
static inline int warn_other_env(const char *program, const cac_agent *agent, const cac_env *env) {
    char *a = spec_text(agent_env_text, agent), *e = spec_text(env_spec_text, env);
    int differ = 0;
    if (a && e && a[0] && strcmp(a, e)) {
        const size_t an = strcspn(a, ":"), en = strcspn(e, ":");
        if (an != en || strncmp(a, e, an) || !a[an] || !e[en]) {
            fprintf(stderr, "%s: warning: the agent was trained in %.*s, not %.*s\n", program,
                    (int)an, a, (int)en, e);
            differ = 1;
        } else {
            differ = spec_differences(program, a + an + 1, e + en + 1, 1, 0);
            differ = spec_differences(program, e + en + 1, a + an + 1, 0, differ);
            if (differ) fprintf(stderr, ": its certificate speaks of that environment\n");
        }
    }
    free(a);
    free(e);
    return differ;
}

/* 1 when path can be opened for reading: a file to continue from, or an input to skip. */
static inline int file_exists(const char *path) {
    FILE *f = fopen(path, "rb");
    if (f) fclose(f);
    return f != NULL;
}

/* Writes text to path through a temporary file and a rename, so a reader never sees half.
 * Returns 0, or prints "PROGRAM: cannot write ..." and returns 1. */
static inline int write_atomic(const char *program, const char *path, const char *text) {
    char tmp[4096];
    if ((size_t)snprintf(tmp, sizeof tmp, "%s.tmp", path) >= sizeof tmp) {
        fprintf(stderr, "%s: cannot write %s: path too long\n", program, path);
        return 1;
    }
    FILE *f = fopen(tmp, "wb");
    if (!f) {
        fprintf(stderr, "%s: cannot write %s: %s\n", program, tmp, strerror(errno));
        return 1;
    }
    const int bad = fputs(text, f) < 0;
    if (fclose(f) != 0 || bad || rename(tmp, path) != 0) {
        fprintf(stderr, "%s: cannot write %s\n", program, path);
        remove(tmp);
        return 1;
    }
    return 0;
}

/* Reads a small text file whole into buf (cap bytes with the final NUL). Returns 1, or 0 when
 * it cannot be opened or does not fit. */
static inline int read_small_file(const char *path, char *buf, size_t cap) {
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    const size_t n = fread(buf, 1, cap, f);
    const int ok = !ferror(f) && n < cap;
    fclose(f);
    if (ok) buf[n] = '\0';
    return ok;
}

static inline double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A whole number in [lo, hi]: digits with an optional suffix k (x 1000) or M (x 1000000),
 * nothing else ("10k" is 10000, "2M" 2000000; "1.5k", "-3", "10x" and "" are not). Returns 1
 * with the value in *out, or prints "PROGRAM: --OPTION: ..." to stderr and returns 0. */
static inline int parse_count(const char *program, const char *option, const char *text,
                              unsigned long long lo, unsigned long long hi,
                              unsigned long long *out) {
    unsigned long long v = 0, scale = 1;
    const char *p = text;
    if (*p < '0' || *p > '9') goto bad;
    for (; *p >= '0' && *p <= '9'; ++p) {
        const unsigned digit = (unsigned)(*p - '0');
        if (v > (~0ULL - digit) / 10) goto range;
        v = 10 * v + digit;
    }
    if (*p == 'k')
        scale = 1000, ++p;
    else if (*p == 'M')
        scale = 1000000, ++p;
    if (*p) goto bad;
    if (v > ~0ULL / scale) goto range;
    v *= scale;
    if (v < lo || v > hi) goto range;
    *out = v;
    return 1;
bad:
    fprintf(stderr, "%s: --%s: '%s' is not a whole number (digits, optionally k or M)\n", program,
            option, text);
    return 0;
range:
    fprintf(stderr, "%s: --%s: '%s' is outside [%llu, %llu]\n", program, option, text, lo, hi);
    return 0;
}

/* The same for an unsigned int. */
static inline int parse_count_u(const char *program, const char *option, const char *text,
                                unsigned lo, unsigned hi, unsigned *out) {
    unsigned long long v;
    if (!parse_count(program, option, text, lo, hi, &v)) return 0;
    *out = (unsigned)v;
    return 1;
}

/* A finite real number in [lo, hi] (strtod's syntax, all of the text). Returns 1 with the
 * value in *out, or prints "PROGRAM: --OPTION: ..." to stderr and returns 0. */
static inline int parse_real(const char *program, const char *option, const char *text, double lo,
                             double hi, double *out) {
    char *end;
    double v;
    errno = 0;
    v = strtod(text, &end);
    if (end == text || *end || errno == ERANGE || v != v) {
        fprintf(stderr, "%s: --%s: '%s' is not a number\n", program, option, text);
        return 0;
    }
    if (!(v >= lo && v <= hi)) {
        fprintf(stderr, "%s: --%s: '%s' is outside [%g, %g]\n", program, option, text, lo, hi);
        return 0;
    }
    *out = v;
    return 1;
}

/* mkdir -p: creates the folder `path` and the folders above it that are missing. Returns 0,
 * or prints "PROGRAM: cannot create folder ...: <reason>" and returns -1. */
static inline int make_dirs(const char *program, const char *path) {
    char buf[4096];
    size_t n = strlen(path), i;
    struct stat st;
    if (n == 0) return 0;
    if (n >= sizeof buf) {
        fprintf(stderr, "%s: cannot create folder %s: path too long\n", program, path);
        return -1;
    }
    memcpy(buf, path, n + 1);
    for (i = 1; i <= n; ++i) {
        if (buf[i] != '/' && buf[i] != '\0') continue;
        if (buf[i - 1] == '/') continue; /* "a//b" */
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
            fprintf(stderr, "%s: cannot create folder %s: %s\n", program, buf, strerror(errno));
            return -1;
        }
        if (stat(buf, &st) != 0 || !S_ISDIR(st.st_mode)) {
            fprintf(stderr, "%s: cannot create folder %s: a file is in the way\n", program, buf);
            return -1;
        }
        buf[i] = path[i];
    }
    return 0;
}

/* mkdir -p of the folder that will hold the file `path` (nothing for a bare file name).
 * Returns 0 or -1 as make_dirs. */
static inline int make_parent_dirs(const char *program, const char *path) {
    char buf[4096];
    const char *slash = strrchr(path, '/');
    size_t n;
    if (!slash || slash == path) return 0;
    n = (size_t)(slash - path);
    if (n >= sizeof buf) {
        fprintf(stderr, "%s: cannot create the folder of %s: path too long\n", program, path);
        return -1;
    }
    memcpy(buf, path, n);
    buf[n] = '\0';
    return make_dirs(program, buf);
}

/* The metrics CSV (train_cartpole --metrics, table2 --metrics, and the Python package's
 * train(metrics=...) with the same columns): one row per progress call. tools/plot.py curves
 * draws it. */
static const char kMetricsHeader[] =
    "stage,env_steps,gradient_steps,episodes,recent_safe_rate,recent_return_safety,"
    "recent_return_navigation,critic_loss_safety,critic_loss_navigation,actor_loss,alpha,"
    "restrict_unconstrained,restrict_projected,restrict_fallback,refused_steps,"
    "elapsed_seconds,check_backtracks,check_rejected,gate_tests,gate_rejections\n";

/* 0 when PATH does not exist, is empty, or starts with this build's metrics header;
 * otherwise -1 with a message: rows appended under another build's columns would be
 * misread. A file that cannot be read is left to the open that follows to report. */
static inline int check_metrics_header(const char *program, const char *path) {
    char line[sizeof kMetricsHeader + 1]; /* a longer first line is cut and differs */
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    const int empty = !fgets(line, sizeof line, f);
    fclose(f);
    if (empty || strcmp(line, kMetricsHeader) == 0) return 0;
    fprintf(stderr,
            "%s: metrics: '%s' has other columns than this build writes (an older build's?); "
            "move it away to start a new one\n",
            program, path);
    return -1;
}

/* Opens PATH for metrics rows: anew ("w") or appending to an earlier run ("a", a resumed
 * training, refused when the file has other columns); the header goes in when the file is
 * empty. NULL with a message on failure. */
static inline FILE *open_metrics(const char *program, const char *path, const char *mode) {
    if (mode[0] == 'a' && check_metrics_header(program, path)) return NULL;
    FILE *f = fopen(path, mode);
    if (!f) {
        fprintf(stderr, "%s: --metrics: cannot write '%s': %s\n", program, path, strerror(errno));
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    if (ftell(f) == 0) fputs(kMetricsHeader, f);
    return f;
}

static inline void write_metrics(FILE *f, int stage, const cac_train_stats *s, double elapsed) {
    fprintf(f,
            "%d,%llu,%llu,%llu,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%llu,%llu,%llu,%llu,%.3f,%llu,"
            "%llu,%llu,%llu\n",
            stage, (unsigned long long)s->env_steps, (unsigned long long)s->gradient_steps,
            (unsigned long long)s->episodes, s->recent_safe_rate, s->recent_return_safety,
            s->recent_return_navigation, s->critic_loss_safety, s->critic_loss_navigation,
            s->actor_loss, s->alpha, (unsigned long long)s->restrict_unconstrained,
            (unsigned long long)s->restrict_projected, (unsigned long long)s->restrict_fallback,
            (unsigned long long)s->refused_steps, elapsed, (unsigned long long)s->check_backtracks,
            (unsigned long long)s->check_rejected, (unsigned long long)s->gate_tests,
            (unsigned long long)s->gate_rejections);
    fflush(f);
}

/* Progress lines of cac_certify: a rollout line every `line_every` rollout steps with rate
 * and ETA, then a fit line every 5000 fit steps. The rollout phase knows its total
 * (call_steps_total); the fit phase's length depends on the samples collected and is not in
 * the stats, so it shows its rate only. Pass a certify_clock as cac_certify's user pointer. */
typedef struct certify_clock {
    double start;     /* of the program, for the elapsed column */
    double fit_since; /* elapsed_seconds at the first fit report, or -1 */
    unsigned long long fit_first;
    unsigned long long next_line;  /* rollout steps at which the next rollout line is due */
    unsigned long long line_every; /* rollout steps between rollout lines */
} certify_clock;

static inline certify_clock certify_clock_start(unsigned long long line_every) {
    certify_clock c = {0, -1, 0, 0, 0};
    c.start = now_seconds();
    c.line_every = line_every;
    return c;
}

static inline int certify_progress(void *user, const cac_train_stats *s) {
    certify_clock *c = (certify_clock *)user;
    if (s->gradient_steps == 0) {
        if (s->env_steps >= c->next_line) {
            const double rate =
                s->elapsed_seconds > 0 ? (double)s->call_steps / s->elapsed_seconds : 0;
            const double eta = rate > 0 ? (double)(s->call_steps_total - s->call_steps) / rate : 0;
            printf(
                "  certify: %llu rollout steps, %llu rollouts, %.0f steps/s, ETA %.0f s, "
                "%.1f s\n",
                (unsigned long long)s->env_steps, (unsigned long long)s->episodes, rate, eta,
                now_seconds() - c->start);
            c->next_line = (s->env_steps / c->line_every + 1) * c->line_every;
        }
    } else {
        if (c->fit_since < 0) {
            c->fit_since = s->elapsed_seconds;
            c->fit_first = (unsigned long long)s->gradient_steps;
        }
        if (s->gradient_steps % 5000 == 0) {
            const double dt = s->elapsed_seconds - c->fit_since;
            printf("  certify: fit step %llu, loss %.4f, %.0f fit steps/s, %.1f s\n",
                   (unsigned long long)s->gradient_steps, s->critic_loss_safety,
                   dt > 0 ? (double)(s->gradient_steps - c->fit_first) / dt : 0.0,
                   now_seconds() - c->start);
        }
    }
    fflush(stdout);
    return 0;
}

#endif
