/* Records episodes of an agent in the auv_pool environment for plotting (see draw_auv).
 *
 * Each episode runs with deterministic actions until the goal, a collision or the time
 * limit, and is written to OUT_PREFIX-K.json (K = 0, 1, ...):
 *   {"layout": <cac_env_describe right after reset>,
 *    "poses": [[x, y, yaw], ...]   one per state, the first included (steps + 1 rows),
 *    "outcome": "goal" | "collision" | "timeout", "steps": N, "seed": S,
 *    "corner": C, "episode": E,
 *    "certificates": [c, ...]      V1(s) / V_max of each state (steps + 1 values),
 *    "actions": [[a, ...], ...]    the action taken in each state but the last (steps rows),
 *    "ranges": [[r, ...], ...]     each state's beam ranges, metres (steps + 1 rows; the
 *                                  beams' angles are the layout's),
 *    "threshold": T | null}        the agent's calibrated threshold of `certified`, if any
 * The poses and ranges are the describe JSON's own numbers, copied verbatim (shortest
 * round-trip form of the simulator's doubles). Files are written to OUT.tmp and renamed.
 * tools/plot.py auv draws them (Fig. 6-7), tools/draw_auv as SVG. The folder of OUT_PREFIX
 * is created when missing.
 *
 * usage: record_auv [--seed N] [--corners] [--episodes N] [--env-options "k=v;..."]
 *                   (AGENT.cac | --untrained) OUT_PREFIX            (--help: the defaults)
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, mkdir */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../examples/example_util.h"
#include "cac/cac.h"

#define MAX_OBS 64
#define MAX_ACT 8
#define MAX_NUMBER 64 /* longest number token copied from the describe JSON */

static int fail(cac_status s, const char *what) {
    fprintf(stderr, "record_auv: %s failed: %s (%s)\n", what, cac_status_string(s),
            cac_last_error());
    return 1;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: record_auv [options] (AGENT.cac | --untrained) OUT_PREFIX\n"
            "  writes OUT_PREFIX-K.json, K = 0, 1, ..., one episode each\n"
            "  --seed N            seed of the environment (and of an --untrained agent)\n"
            "                      (default 1)\n"
            "  --episodes N        episodes per environment, each on a new layout (default 1)\n"
            "  --corners           one environment per start corner (start_corner=0..3:\n"
            "                      (-,-), (+,-), (+,+), (-,+)), each running the episodes;\n"
            "                      files are numbered corner * episodes + episode\n"
            "  --env-options TEXT  more auv_pool options, joined to start_corner by ';'\n"
            "  --untrained         a fresh agent (actor_hidden=16;critic_hidden=16) instead of\n"
            "                      AGENT.cac, for smoke tests\n"
            "  --help              this text\n");
}

/* ---- a minimal reader for the describe JSON ------------------------------------------ */

static const char *skip_ws(const char *p) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    return p;
}

/* p at '"': returns the position after the closing quote, or NULL. */
static const char *skip_string(const char *p) {
    for (++p; *p; ++p) {
        if (*p == '\\') {
            if (!*++p) return NULL;
        } else if (*p == '"') {
            return p + 1;
        }
    }
    return NULL;
}

/* Returns the position after the value starting at p (no leading blanks), or NULL. */
static const char *skip_value(const char *p) {
    int depth = 0;
    if (*p == '"') return skip_string(p);
    if (*p != '{' && *p != '[') { /* number, true, false, null */
        const char *q = p;
        while (*q && !strchr(",}] \t\n\r", *q)) ++q;
        return q > p ? q : NULL;
    }
    while (*p) {
        if (*p == '"') {
            if (!(p = skip_string(p))) return NULL;
            continue;
        }
        if (*p == '{' || *p == '[') ++depth;
        if (*p == '}' || *p == ']') {
            if (--depth == 0) return p + 1;
        }
        ++p;
    }
    return NULL;
}

/* obj at '{': the start of the value of member `key` (keys without escapes), or NULL. */
static const char *object_member(const char *obj, const char *key) {
    const size_t n = strlen(key);
    const char *p;
    if (!obj || *obj != '{') return NULL;
    p = skip_ws(obj + 1);
    if (*p == '}') return NULL;
    for (;;) {
        const char *k = p, *end;
        if (*p != '"' || !(end = skip_string(p))) return NULL;
        p = skip_ws(end);
        if (*p != ':') return NULL;
        p = skip_ws(p + 1);
        if ((size_t)(end - k) == n + 2 && !strncmp(k + 1, key, n)) return p;
        if (!(p = skip_value(p))) return NULL;
        p = skip_ws(p);
        if (*p != ',') return NULL;
        p = skip_ws(p + 1);
    }
}

/* The finite number at `value`: its text (verbatim, NUL-terminated) and its value. */
static int read_number(const char *value, char text[MAX_NUMBER], double *out) {
    const char *end = value ? skip_value(value) : NULL;
    char *stop;
    size_t n;
    if (!end || (n = (size_t)(end - value)) >= MAX_NUMBER) return 0;
    memcpy(text, value, n);
    text[n] = '\0';
    *out = strtod(text, &stop);
    return stop != text && *stop == '\0' && isfinite(*out);
}

/* The vehicle's pose in describe JSON `json` as text "[x,y,yaw]" (exact numbers). */
static int read_pose(const char *json, char *pose, size_t cap) {
    static const char *keys[3] = {"x", "y", "yaw"};
    const char *vehicle = object_member(skip_ws(json), "vehicle");
    char text[3][MAX_NUMBER];
    double v;
    int i;
    if (!vehicle) return 0;
    for (i = 0; i < 3; ++i)
        if (!read_number(object_member(vehicle, keys[i]), text[i], &v)) return 0;
    return snprintf(pose, cap, "[%s,%s,%s]", text[0], text[1], text[2]) < (int)cap;
}

/* The corner (0..3) of the start position in `json`, or -1. */
static int read_corner(const char *json) {
    const char *start = object_member(skip_ws(json), "start");
    char text[MAX_NUMBER];
    double x, y;
    if (!read_number(object_member(start, "x"), text, &x) ||
        !read_number(object_member(start, "y"), text, &y))
        return -1;
    return y < 0 ? (x < 0 ? 0 : 1) : (x < 0 ? 3 : 2);
}

/* ---- a growing string, for the arrays written after the poses ------------------------ */

typedef struct string_builder {
    char *data;
    size_t len, cap;
    int failed; /* out of memory once: the rest is dropped and the episode fails */
} string_builder;

static void append(string_builder *b, const char *fmt, ...) {
    va_list args;
    int n;
    if (b->failed) return;
    va_start(args, fmt);
    n = vsnprintf(b->data ? b->data + b->len : NULL, b->data ? b->cap - b->len : 0, fmt, args);
    va_end(args);
    if (n < 0) {
        b->failed = 1;
        return;
    }
    if (b->len + (size_t)n + 1 > b->cap) {
        size_t cap = 2 * b->cap + (size_t)n + 256;
        char *grown = (char *)realloc(b->data, cap);
        if (!grown) {
            b->failed = 1;
            return;
        }
        b->data = grown;
        b->cap = cap;
        va_start(args, fmt);
        vsnprintf(b->data + b->len, b->cap - b->len, fmt, args);
        va_end(args);
    }
    b->len += (size_t)n;
}

/* Appends the beam ranges of describe JSON `json` as "[r,r,...]" (exact numbers). */
static int append_ranges(string_builder *b, const char *json) {
    const char *p = object_member(skip_ws(json), "beams");
    char text[MAX_NUMBER];
    double v;
    int first = 1;
    if (!p || *p != '[') return 0;
    append(b, "[");
    for (p = skip_ws(p + 1); *p != ']'; p = skip_ws(p + 1)) {
        if (!read_number(object_member(p, "range"), text, &v)) return 0;
        append(b, first ? "%s" : ",%s", text);
        first = 0;
        if (!(p = skip_value(p))) return 0;
        p = skip_ws(p);
        if (*p == ']') break;
        if (*p != ',') return 0;
    }
    append(b, "]");
    return 1;
}

/* Appends V1(s) / V_max of the state whose observation is obs. */
static cac_status append_certificate(string_builder *b, const cac_agent *agent, const float *obs,
                                     size_t obs_dim, int first) {
    cac_safety safety;
    cac_status s = cac_query_safety(agent, obs, obs_dim, NULL, 0, &safety);
    if (s == CAC_OK) append(b, first ? "%.6g" : ",%.6g", (double)safety.certificate);
    return s;
}

/* ---- describe with a growing buffer --------------------------------------------------- */

typedef struct text_buffer {
    char *data;
    size_t cap;
} text_buffer;

static cac_status describe(const cac_env *env, text_buffer *buf) {
    int attempt;
    for (attempt = 0; attempt < 8; ++attempt) {
        size_t written = 0;
        char *grown;
        cac_status s = cac_env_describe(env, buf->data, buf->cap, &written);
        if (s != CAC_ERR_BUFFER_TOO_SMALL) return s;
        if (written <= buf->cap) return s; /* no progress: report it as it is */
        if (!(grown = (char *)realloc(buf->data, written))) {
            fprintf(stderr, "record_auv: out of memory (describe buffer of %lu bytes)\n",
                    (unsigned long)written);
            return CAC_ERR_NOMEM;
        }
        buf->data = grown;
        buf->cap = written;
    }
    return CAC_ERR_BUFFER_TOO_SMALL;
}

/* ---- one episode ---------------------------------------------------------------------- */

typedef struct run_config {
    unsigned long long seed;
    int corner; /* -1: drawn by the environment */
    unsigned long episode;
    const char *path;
    unsigned long long number, total; /* this is episode `number` (from 1) of `total` */
    double start;                     /* now_seconds() when the first episode began */
} run_config;

static int io_error(const char *what, const char *path) {
    fprintf(stderr, "record_auv: %s %s: %s\n", what, path, strerror(errno));
    return 1;
}

/* Runs one episode of agent on env and writes cfg->path. Returns 0 on success. */
static int run_episode(cac_agent *agent, cac_env *env, size_t obs_dim, size_t act_dim,
                       const run_config *cfg, text_buffer *buf) {
    float obs[MAX_OBS], action[MAX_ACT];
    char pose[3 * MAX_NUMBER + 8], *tmp;
    const char *outcome = "timeout";
    unsigned long steps = 0;
    int corner = cfg->corner, rc = 1;
    size_t k;
    FILE *f = NULL;
    cac_status s;
    cac_calibration calibration;
    /* filled as the episode runs, written after the poses */
    string_builder certificates = {NULL, 0, 0, 0}, actions = {NULL, 0, 0, 0},
                   ranges = {NULL, 0, 0, 0};

    if (!(tmp = (char *)malloc(strlen(cfg->path) + 5))) {
        fprintf(stderr, "record_auv: out of memory\n");
        return 1;
    }
    strcpy(tmp, cfg->path);
    strcat(tmp, ".tmp");

    if ((s = cac_env_reset(env, obs, obs_dim)) != CAC_OK) {
        rc = fail(s, "cac_env_reset");
        goto done;
    }
    if ((s = describe(env, buf)) != CAC_OK) {
        rc = fail(s, "cac_env_describe");
        goto done;
    }
    if (!read_pose(buf->data, pose, sizeof pose)) {
        fprintf(stderr, "record_auv: no vehicle pose in the describe JSON: %.200s\n", buf->data);
        goto done;
    }
    if (corner < 0) corner = read_corner(buf->data);
    if (!append_ranges(&ranges, buf->data)) {
        fprintf(stderr, "record_auv: no beam ranges in the describe JSON: %.200s\n", buf->data);
        goto done;
    }
    if ((s = append_certificate(&certificates, agent, obs, obs_dim, 1)) != CAC_OK) {
        rc = fail(s, "cac_query_safety");
        goto done;
    }
    if (!(f = fopen(tmp, "w"))) {
        rc = io_error("cannot create", tmp);
        goto done;
    }
    fprintf(f, "{\"layout\":%s,\n\"poses\":[%s", buf->data, pose);
    for (;;) {
        cac_step_info info;
        if ((s = cac_agent_act(agent, obs, obs_dim, 1, action, act_dim)) != CAC_OK) {
            rc = fail(s, "cac_agent_act");
            goto done;
        }
        if ((s = cac_env_step(env, action, act_dim, obs, obs_dim, &info)) != CAC_OK) {
            rc = fail(s, "cac_env_step");
            goto done;
        }
        append(&actions, steps ? ",[" : "[");
        for (k = 0; k < act_dim; ++k) append(&actions, k ? ",%.6g" : "%.6g", (double)action[k]);
        append(&actions, "]");
        ++steps;
        if ((s = append_certificate(&certificates, agent, obs, obs_dim, 0)) != CAC_OK) {
            rc = fail(s, "cac_query_safety");
            goto done;
        }
        if ((s = describe(env, buf)) != CAC_OK) {
            rc = fail(s, "cac_env_describe");
            goto done;
        }
        if (!read_pose(buf->data, pose, sizeof pose)) {
            fprintf(stderr, "record_auv: no vehicle pose in the describe JSON: %.200s\n",
                    buf->data);
            goto done;
        }
        fprintf(f, ",\n%s", pose);
        append(&ranges, ",\n");
        if (!append_ranges(&ranges, buf->data)) {
            fprintf(stderr, "record_auv: no beam ranges in the describe JSON: %.200s\n", buf->data);
            goto done;
        }
        if (info.terminated) {
            /* auv_pool terminates at the goal or on contact; anything else left the safe set */
            outcome = info.goal_reached ? "goal" : "collision";
            break;
        }
        if (info.truncated) break;
    }
    if (certificates.failed || actions.failed || ranges.failed) {
        fprintf(stderr, "record_auv: out of memory\n");
        goto done;
    }
    fprintf(f,
            "],\n\"outcome\":\"%s\",\"steps\":%lu,\"seed\":%llu,\"corner\":%d,\"episode\":%lu,\n",
            outcome, steps, cfg->seed, corner, cfg->episode);
    fprintf(f, "\"certificates\":[%s],\n\"actions\":[%s],\n\"ranges\":[%s],\n", certificates.data,
            actions.data ? actions.data : "", ranges.data);
    if (cac_agent_calibration(agent, &calibration) == CAC_OK)
        fprintf(f, "\"threshold\":%.9g}\n", calibration.threshold);
    else
        fputs("\"threshold\":null}\n", f);
    if (ferror(f)) {
        rc = io_error("cannot write", tmp);
        goto done;
    }
    if (fclose(f)) {
        f = NULL;
        rc = io_error("cannot write", tmp);
        goto done;
    }
    f = NULL;
    if (rename(tmp, cfg->path)) {
        rc = io_error("cannot rename to", cfg->path);
        goto done;
    }
    {
        const double dt = now_seconds() - cfg->start, rate = dt > 0 ? cfg->number / dt : 0;
        printf("%s: corner %d, %s after %lu steps  [%llu/%llu, %.2f episodes/s, ETA %.0f s]\n",
               cfg->path, corner, outcome, steps, cfg->number, cfg->total, rate,
               rate > 0 ? (double)(cfg->total - cfg->number) / rate : 0.0);
        fflush(stdout);
    }
    rc = 0;
done:
    if (f) fclose(f);
    if (rc) remove(tmp);
    free(tmp);
    free(certificates.data);
    free(actions.data);
    free(ranges.data);
    return rc;
}

/* ---- main ----------------------------------------------------------------------------- */

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"seed", required_argument, 0, 's'},
                                             {"episodes", required_argument, 0, 'e'},
                                             {"env-options", required_argument, 0, 'E'},
                                             {"corners", no_argument, 0, 'c'},
                                             {"untrained", no_argument, 0, 'u'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    const char *positional[2] = {NULL, NULL}, *env_options = "";
    unsigned long long seed = 1, episodes = 1;
    int n_positional = 0, corners = 0, untrained = 0, i, rc = 0, first, last, c, opt, ok = 1;
    size_t obs_dim = 0, act_dim = 0, agent_obs = 0, agent_act = 0;
    const char *agent_path, *prefix;
    cac_agent *agent = NULL;
    cac_env *env = NULL, *probe = NULL;
    text_buffer buf = {NULL, 0};
    char *options = NULL, *path = NULL;
    double start = now_seconds();
    cac_status s;

    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case 's':
                ok = parse_count("record_auv", "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'e':
                ok = parse_count("record_auv", "episodes", optarg, 1, 1000000000, &episodes);
                break;
            case 'E':
                env_options = optarg;
                break;
            case 'c':
                corners = 1;
                break;
            case 'u':
                untrained = 1;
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
    for (i = optind; i < argc && n_positional < 2; ++i) positional[n_positional++] = argv[i];
    if (i != argc || n_positional != (untrained ? 1 : 2)) {
        usage(stderr);
        return EXIT_USAGE;
    }
    agent_path = untrained ? NULL : positional[0];
    prefix = positional[n_positional - 1];
    if (make_parent_dirs("record_auv", prefix)) return 1;
    if (cac_version() / 10000 != CAC_VERSION_MAJOR) {
        fprintf(stderr, "record_auv: library %s does not match header %d.%d\n",
                cac_version_string(), CAC_VERSION_MAJOR, CAC_VERSION_MINOR);
        return 1;
    }

    options = (char *)malloc(strlen(env_options) + 32);
    path = (char *)malloc(strlen(prefix) + 32);
    buf.cap = 512; /* grown on demand from the size the library asks for */
    buf.data = (char *)malloc(buf.cap);
    if (!options || !path || !buf.data) {
        fprintf(stderr, "record_auv: out of memory\n");
        rc = 1;
        goto done;
    }

    first = corners ? 0 : -1;
    last = corners ? 3 : -1;
    for (c = first; c <= last && rc == 0; ++c) {
        unsigned long long e;
        if (c >= 0)
            sprintf(options, "start_corner=%d%s%s", c, *env_options ? ";" : "", env_options);
        else
            strcpy(options, env_options);
        if ((s = cac_env_create("auv_pool", options, seed, &env)) != CAC_OK) {
            rc = fail(s, "cac_env_create(auv_pool)");
            break;
        }
        if ((s = cac_env_dims(env, &obs_dim, &act_dim)) != CAC_OK) {
            rc = fail(s, "cac_env_dims");
            break;
        }
        if (obs_dim > MAX_OBS || act_dim > MAX_ACT || act_dim == 0) {
            fprintf(stderr, "record_auv: unsupported dimensions obs %lu, act %lu\n",
                    (unsigned long)obs_dim, (unsigned long)act_dim);
            rc = 1;
            break;
        }
        if (!agent) {
            if (untrained)
                s = cac_agent_create(obs_dim, act_dim, "actor_hidden=16;critic_hidden=16", seed,
                                     &agent);
            else
                s = cac_agent_load(agent_path, &agent);
            if (s != CAC_OK) {
                rc = fail(s, untrained ? "cac_agent_create" : "cac_agent_load");
                break;
            }
            if ((s = cac_agent_dims(agent, &agent_obs, &agent_act)) != CAC_OK) {
                rc = fail(s, "cac_agent_dims");
                break;
            }
            /* --corners sets start_corner itself: compare with --env-options alone. */
            if ((s = cac_env_create("auv_pool", env_options, seed, &probe)) != CAC_OK) {
                rc = fail(s, "cac_env_create(auv_pool)");
                break;
            }
            warn_other_env("record_auv", agent, probe);
            cac_env_destroy(probe);
            probe = NULL;
            if (agent_obs != obs_dim || agent_act != act_dim) {
                fprintf(stderr,
                        "record_auv: the agent has obs %lu / act %lu, auv_pool needs %lu / %lu\n",
                        (unsigned long)agent_obs, (unsigned long)agent_act, (unsigned long)obs_dim,
                        (unsigned long)act_dim);
                rc = 1;
                break;
            }
        }
        for (e = 0; e < episodes && rc == 0; ++e) {
            run_config cfg;
            unsigned long long index = (c >= 0 ? (unsigned long long)c * episodes : 0) + e;
            sprintf(path, "%s-%llu.json", prefix, index);
            cfg.seed = seed;
            cfg.corner = c;
            cfg.episode = (unsigned long)e;
            cfg.path = path;
            cfg.number = (c >= 0 ? (unsigned long long)c * episodes : 0) + e + 1;
            cfg.total = (corners ? 4 : 1) * episodes;
            cfg.start = start;
            rc = run_episode(agent, env, obs_dim, act_dim, &cfg, &buf);
        }
        cac_env_destroy(env);
        env = NULL;
    }
done:
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    free(buf.data);
    free(options);
    free(path);
    return rc;
}
