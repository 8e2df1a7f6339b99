/* The push loop: the host steps its own simulator (examples/double_integrator.h, a cart
 * between two walls that must come to rest close to the right one), hands every transition
 * to the agent with cac_agent_observe, and decides itself when to learn with
 * cac_agent_update. The library never calls the host: this is the way in for a system that
 * cannot be wrapped in callbacks (a real robot, a simulator that owns its own loop).
 *
 * The host chooses the actions (uniform random for the first --warmup steps, then the
 * agent's stochastic policy), the episode boundaries (terminated: the cart left the safe
 * set; truncated: the time limit) and the ratio of gradient steps to transitions. Stage 1
 * (safety) runs for --stage1 transitions, then cac_agent_set_stage(agent, 2) and stage 2
 * (the goal under the safety restriction) for --stage2 more. At the end the host runs the
 * deterministic policy on episodes of another simulator and counts the safe ones.
 *
 * usage: push_loop [--stage1 N] [--stage2 N] [--warmup N] [--update-every K] [--seed N]
 *                  [--episodes N]
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "cac/cac.h"
#include "double_integrator.h"
#include "example_util.h"

/* As in examples/custom_env.c, which trains the same system through cac_train. */
static const char *kOptions =
    "actor_hidden=32,32;critic_hidden=32,32;batch=64;gamma=0.95;lr_actor=1e-3;lr_critic=1e-3;"
    "lyapunov_power=0.5;unsafe_terminal_lyapunov=4.25";

typedef struct loop {
    double_integrator sim;
    float obs[DI_OBS], barrier[DI_BARRIERS], lyapunov;
    uint64_t rng;                              /* the host's own: warmup actions, seeds */
    unsigned long long stored, gradient_steps; /* what the host did */
    unsigned long long warmup, update_every;   /* gradient steps after each K-th transition */
} loop;

/* `n` more transitions of the host's loop, each stored and followed by a gradient step
 * when its turn comes. */
static int run(cac_agent *agent, loop *h, unsigned long long n) {
    unsigned long long i;
    for (i = 0; i < n; ++i) {
        float action, next_obs[DI_OBS], next_barrier[DI_BARRIERS], next_lyapunov;
        int at_goal;
        cac_transition t;
        if (h->stored < h->warmup)
            action = (float)di_uniform(&h->rng, -1, 1);
        else if (check(cac_agent_act(agent, h->obs, DI_OBS, 0, &action, DI_ACT), "cac_agent_act"))
            return 1;
        t.terminated = di_step(&h->sim, action, next_obs, next_barrier, &next_lyapunov, &at_goal);
        t.truncated = !t.terminated && h->sim.steps >= DI_MAX_STEPS;
        t.obs = h->obs;
        t.action = &action;
        t.next_obs = next_obs;
        t.barrier = h->barrier;
        t.next_barrier = next_barrier;
        t.n_barriers = DI_BARRIERS;
        t.lyapunov = h->lyapunov;
        t.next_lyapunov = next_lyapunov;
        if (check(cac_agent_observe(agent, &t), "cac_agent_observe")) return 1; /* copied */
        ++h->stored;
        /* No gradient step during the warmup (it also fills the first batch), then one
         * after every K-th transition. */
        if (h->stored > h->warmup && (h->stored - h->warmup) % h->update_every == 0) {
            if (check(cac_agent_update(agent, 1), "cac_agent_update")) return 1;
            ++h->gradient_steps;
        }
        if (t.terminated || t.truncated) {
            di_reset(&h->sim, h->rng++, h->obs, h->barrier, &h->lyapunov);
        } else {
            h->obs[0] = next_obs[0], h->obs[1] = next_obs[1];
            h->barrier[0] = next_barrier[0], h->barrier[1] = next_barrier[1];
            h->lyapunov = next_lyapunov;
        }
    }
    return 0;
}

/* The deterministic policy on `episodes` episodes of a simulator of its own. */
static int evaluate(cac_agent *agent, uint64_t salt, unsigned episodes, const char *label) {
    double_integrator sim = {0, 0, 0, 0};
    unsigned e, safe = 0, goal = 0;
    sim.salt = salt;
    for (e = 0; e < episodes; ++e) {
        float obs[DI_OBS], barrier[DI_BARRIERS], lyapunov, action;
        int unsafe = 0, at_goal = 0;
        di_reset(&sim, e, obs, barrier, &lyapunov);
        while (!unsafe && sim.steps < DI_MAX_STEPS) {
            if (check(cac_agent_act(agent, obs, DI_OBS, 1, &action, DI_ACT), "cac_agent_act"))
                return 1;
            unsafe = di_step(&sim, action, obs, barrier, &lyapunov, &at_goal);
        }
        safe += (unsigned)!unsafe;
        goal += (unsigned)(!unsafe && at_goal);
    }
    printf("%s: safe rate %.1f%%, at the goal %.1f%% (%u episodes)\n", label,
           100.0 * safe / episodes, 100.0 * goal / episodes, episodes);
    return 0;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: push_loop [options]\n"
            "  --stage1 N         stage-1 (safety) transitions (default 6000)\n"
            "  --stage2 N         stage-2 (goal) transitions after them (default 12000)\n"
            "  --warmup N         first transitions with random actions and no gradient step\n"
            "                     (default 500; at least the agent's batch, 64)\n"
            "  --update-every K   one gradient step after every K-th later transition (default 1)\n"
            "  --seed N           seed of the agent and of the host's episodes (default 1)\n"
            "  --episodes N       evaluation episodes after each stage (default 100)\n"
            "  --help             this text\n"
            "N and K take a k or M suffix (6k = 6000).\n");
}

int main(int argc, char **argv) {
    static const struct option longopts[] = {
        {"stage1", required_argument, 0, '1'}, {"stage2", required_argument, 0, '2'},
        {"warmup", required_argument, 0, 'w'}, {"update-every", required_argument, 0, 'u'},
        {"seed", required_argument, 0, 's'},   {"episodes", required_argument, 0, 'e'},
        {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    unsigned long long stage1 = 6000, stage2 = 12000, seed = 1;
    unsigned episodes = 100;
    loop h = {{0, 0, 0, 0}, {0, 0}, {0, 0}, 0, 0, 0, 0, 500, 1};
    cac_agent *agent = NULL;
    cac_train_stats st;
    int opt, ok = 1, status = 1;
    while ((opt = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (opt) {
            case '1':
                ok = parse_count("push_loop", "stage1", optarg, 0, 1000000000, &stage1);
                break;
            case '2':
                ok = parse_count("push_loop", "stage2", optarg, 0, 1000000000, &stage2);
                break;
            case 'w':
                ok = parse_count("push_loop", "warmup", optarg, 64, 1000000000, &h.warmup);
                break;
            case 'u':
                ok = parse_count("push_loop", "update-every", optarg, 1, 1000, &h.update_every);
                break;
            case 's':
                ok = parse_count("push_loop", "seed", optarg, 0, ~0ULL, &seed);
                break;
            case 'e':
                ok = parse_count_u("push_loop", "episodes", optarg, 1, 100000, &episodes);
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
    if (check(cac_agent_create(DI_OBS, DI_ACT, kOptions, seed, &agent), "cac_agent_create"))
        return 1;
    h.sim.salt = seed;
    h.rng = seed;
    di_reset(&h.sim, h.rng++, h.obs, h.barrier, &h.lyapunov);
    printf(
        "cac %s: the host's double integrator, pushed; seed %llu, stage 1 %llu transitions,"
        " stage 2 %llu\n",
        cac_version_string(), seed, stage1, stage2);
    if (run(agent, &h, stage1) || evaluate(agent, seed + 1000, episodes, "after stage 1"))
        goto done;
    /* The same buffer goes on into stage 2: the stored Lyapunov values give its rewards. */
    if (check(cac_agent_set_stage(agent, 2), "cac_agent_set_stage") || run(agent, &h, stage2) ||
        evaluate(agent, seed + 1000, episodes, "after stage 2"))
        goto done;
    if (check(cac_agent_stats_sized(agent, &st, sizeof st), "cac_agent_stats_sized")) goto done;
    printf("stored %llu transitions, took %llu gradient steps (the agent counts %llu)\n", h.stored,
           h.gradient_steps, (unsigned long long)st.gradient_steps);
    status = st.gradient_steps == h.gradient_steps ? 0 : 1;
done:
    cac_agent_destroy(agent);
    return status;
}
