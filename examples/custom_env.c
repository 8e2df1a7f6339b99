/* A host-defined environment: the host's own simulator (examples/double_integrator.h, a
 * cart between two walls that must come to rest close to the right one) handed to the
 * library through cac_env_create_custom, then trained with cac_train, stage 1 (safety) and
 * stage 2 (the goal under the safety restriction), like a built-in environment.
 *
 * The library calls the host back: reset(seed) starts an episode, step(action) advances it.
 * Both report the observation, the barrier values h_i (>= 0 on the safe set) and the
 * Lyapunov value l (0 at the goal); the agent computes its rewards from those values.
 *
 * usage: custom_env [--stage1 STEPS] [--stage2 STEPS] [--seed N] [--episodes N] [--out PATH]
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "cac/cac.h"
#include "double_integrator.h"
#include "example_util.h"

/* ---- the callbacks: the library's view of the host's simulator -------------------------- */

static int reset_cb(void *user, uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    di_reset((double_integrator *)user, seed, obs, barrier, lyapunov);
    return 0; /* nonzero would make the library's call fail with CAC_ERR_INTERNAL */
}

static int step_cb(void *user, const float *action, float *next_obs, float *barrier,
                   float *lyapunov, int *terminated, int *goal_reached) {
    *terminated =
        di_step((double_integrator *)user, action[0], next_obs, barrier, lyapunov, goal_reached);
    return 0;
}

/* Called once by cac_env_destroy: the environment owns the simulator it was given. */
static void destroy_cb(void *user) {
    free(user);
}

/* An environment on a new simulator; `salt` keeps the episodes of two environments apart
 * (the library draws every host environment's reset seeds from the same sequence). */
static int make_env(uint64_t salt, cac_env **out) {
    cac_env_callbacks cb = {0};
    double_integrator *sim = calloc(1, sizeof *sim);
    if (!sim) return 1;
    sim->salt = salt;
    cb.obs_dim = DI_OBS;
    cb.act_dim = DI_ACT;
    cb.n_barriers = DI_BARRIERS;
    cb.max_episode_steps = DI_MAX_STEPS; /* then the library truncates the episode */
    cb.reset = reset_cb;
    cb.step = step_cb;
    cb.destroy = destroy_cb;
    if (check(cac_env_create_custom(&cb, sim, out), "cac_env_create_custom")) {
        free(sim); /* not taken over on failure */
        return 1;
    }
    return 0;
}

static int evaluate(cac_agent *agent, uint64_t salt, unsigned episodes, const char *label) {
    cac_env *env = NULL;
    cac_eval_result r;
    if (make_env(salt, &env)) return 1;
    if (check(cac_evaluate(agent, env, episodes, &r), "cac_evaluate")) {
        cac_env_destroy(env);
        return 1;
    }
    printf("%s: safe rate %.1f%%, at the goal %.1f%%, mean length %.1f (%u episodes)\n", label,
           100 * r.safe_rate, 100 * r.goal_rate, r.mean_length, r.episodes);
    cac_env_destroy(env);
    return 0;
}

/* Small networks for a 2-D state, and a shorter horizon (gamma 0.95: 20 steps, one second)
 * with faster rates, so that both stages learn in seconds. The navigation rewards see
 * sqrt(l) (lyapunov_power=0.5), whose cost does not flatten out next to the goal as l does.
 * An unsafe ending is priced as staying at the largest l of the safe set forever (4.24, at
 * p = -1 moving right at v = 2), so leaving the safe set never looks cheaper than the goal. */
static const char *kOptions =
    "actor_hidden=32,32;critic_hidden=32,32;batch=64;warmup=500;gamma=0.95;lr_actor=1e-3;"
    "lr_critic=1e-3;lyapunov_power=0.5;unsafe_terminal_lyapunov=4.25";

static void usage(FILE *to) {
    fprintf(to,
            "usage: custom_env [options]\n"
            "  --stage1 STEPS   stage-1 (safety) environment steps (default 6000)\n"
            "  --stage2 STEPS   stage-2 (goal) environment steps (default 12000)\n"
            "  --seed N         seed of the agent and of the training episodes (default 1)\n"
            "  --episodes N     evaluation episodes after each stage (default 100)\n"
            "  --out PATH       also save the trained agent there (default: not saved)\n"
            "  --help           this text\n"
            "STEPS and N take a k or M suffix (6k = 6000).\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {{"stage1", required_argument, 0, '1'},
                                             {"stage2", required_argument, 0, '2'},
                                             {"seed", required_argument, 0, 's'},
                                             {"episodes", required_argument, 0, 'e'},
                                             {"out", required_argument, 0, 'o'},
                                             {"help", no_argument, 0, 'h'},
                                             {0, 0, 0, 0}};
    unsigned long long stage1 = 6000, stage2 = 12000, seed = 1;
    unsigned episodes = 100;
    const char *out = NULL;
    cac_env *env = NULL;
    cac_agent *agent = NULL;
    int opt, ok = 1, status = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case '1':
                ok = parse_count("custom_env", "stage1", optarg, 0, 1000000000, &stage1);
                break;
            case '2':
                ok = parse_count("custom_env", "stage2", optarg, 0, 1000000000, &stage2);
                break;
            case 's':
                ok = parse_count("custom_env", "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'e':
                ok = parse_count_u("custom_env", "episodes", optarg, 1, 100000, &episodes);
                break;
            case 'o':
                out = optarg;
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
    if (out && make_parent_dirs("custom_env", out)) return 1;

    if (make_env(seed, &env) ||
        check(cac_agent_create(DI_OBS, DI_ACT, kOptions, seed, &agent), "cac_agent_create"))
        goto done;
    printf("cac %s: the host's double integrator, seed %llu, stage 1 %llu steps, stage 2 %llu\n",
           cac_version_string(), seed, stage1, stage2);
    /* Evaluation episodes come from another simulator (salt seed + 1000). */
    if (evaluate(agent, seed + 1000, episodes, "before training")) goto done;
    if (check(cac_train(agent, env, 1, stage1, NULL, NULL), "cac_train (stage 1)") ||
        evaluate(agent, seed + 1000, episodes, "after stage 1"))
        goto done;
    if (check(cac_train(agent, env, 2, stage2, NULL, NULL), "cac_train (stage 2)") ||
        evaluate(agent, seed + 1000, episodes, "after stage 2"))
        goto done;
    if (out) {
        if (check(cac_agent_save(agent, out), "cac_agent_save")) goto done;
        printf("saved %s\n", out);
    }
    status = 0;
done:
    cac_agent_destroy(agent);
    cac_env_destroy(env); /* calls destroy_cb */
    return status;
}
