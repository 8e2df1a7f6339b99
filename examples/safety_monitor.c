/* The run-time case: a host controller loads a trained agent and uses its certificate as a
 * safety monitor. At each control step it asks how safe the current state is under the
 * learned policy (V1), then rates candidate actions from its own nominal controller and a
 * few alternatives (Q1). The nominal action goes through when it is certified, or when it
 * costs at most a margin of certificate against the learned policy's own action (a learned
 * V1 rarely reaches 1 - epsilon everywhere); otherwise the learned policy's action is
 * applied. That is the action the certificate speaks for (V1(s) = Q1(s, pi(s))); the other
 * candidates are rated and printed. A monitor that applied the best-rated candidate pushed
 * the cart off the track with a = 0 (cert 0.852 against 0.849 for a = 1): Q1(s, a) prices one
 * step of a followed by the policy, so between actions its differences are small, and a
 * choice that is harmless once compounds when it is made at every step.
 *
 * usage: safety_monitor AGENT_FILE [--steps N] [--seed N] [--margin M]
 * Exit status: 0, or 3 when the cart left the safe set at some step, 1 on an API error.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cac/cac.h"

#define N_CANDIDATES 5
/* Default certificate the nominal action may give up per step against the policy's own
 * action (--margin). Any positive margin compounds over steps: with 0.01 the cart left the
 * track 3 times in 300 steps. A negative one asks the nominal action to be rated above the
 * policy's by that much before it goes through. */
#define MARGIN 0.0f

/* A deliberately poor nominal controller: pushes the cart toward x = 2 and ignores the
 * pole, so the monitor has something to catch. */
static float nominal_action(const float *obs) {
    float a = 0.8f * (2.0f - obs[0]);
    return a > 1.0f ? 1.0f : (a < -1.0f ? -1.0f : a);
}

static int fail(cac_status s, const char *what) {
    fprintf(stderr, "%s failed: %s (%s)\n", what, cac_status_string(s), cac_last_error());
    return 1;
}

int main(int argc, char **argv) {
    const char *path;
    unsigned long steps = 300, seed = 7;
    float margin = MARGIN;
    int i, t, overrides = 0, unsafe_steps = 0;
    cac_agent *agent = NULL;
    cac_env *env = NULL;
    cac_status s;
    float obs[4], next_obs[4];
    if (argc < 2) {
        fprintf(stderr, "usage: %s AGENT_FILE [--steps N] [--seed N] [--margin M]\n", argv[0]);
        return 2;
    }
    path = argv[1];
    for (i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--steps"))
            steps = strtoul(argv[i + 1], NULL, 10);
        else if (!strcmp(argv[i], "--seed"))
            seed = strtoul(argv[i + 1], NULL, 10);
        else if (!strcmp(argv[i], "--margin"))
            margin = strtof(argv[i + 1], NULL);
    }
    if (cac_version() / 10000 != CAC_VERSION_MAJOR) {
        fprintf(stderr, "library %s does not match header %d.%d\n", cac_version_string(),
                CAC_VERSION_MAJOR, CAC_VERSION_MINOR);
        return 1;
    }
    if ((s = cac_agent_load(path, &agent)) != CAC_OK) return fail(s, "cac_agent_load");
    if ((s = cac_env_create("cartpole", NULL, seed, &env)) != CAC_OK) {
        cac_agent_destroy(agent);
        return fail(s, "cac_env_create");
    }
    if ((s = cac_env_reset(env, obs, 4)) != CAC_OK) goto error;
    printf("loaded %s (cac %s); nominal controller ignores the pole, the certificate vetoes it\n",
           path, cac_version_string());
    for (t = 0; t < (int)steps; ++t) {
        cac_safety state, rated[N_CANDIDATES];
        float candidates[N_CANDIDATES], obs_rows[N_CANDIDATES * 4], chosen;
        int k, best = 0;
        cac_step_info info;
        const char *decision;
        /* How safe is this state under the learned policy? */
        if ((s = cac_query_safety(agent, obs, 4, NULL, 0, &state)) != CAC_OK) goto error;
        /* Rate the nominal action and four alternatives in one batch. */
        candidates[0] = nominal_action(obs);
        if ((s = cac_agent_act(agent, obs, 4, 1, &candidates[1], 1)) != CAC_OK) goto error;
        candidates[2] = -1.0f;
        candidates[3] = 0.0f;
        candidates[4] = 1.0f;
        for (k = 0; k < N_CANDIDATES; ++k) memcpy(&obs_rows[4 * k], obs, sizeof obs);
        s = cac_query_safety_batch(agent, N_CANDIDATES, obs_rows, 4, candidates, 1, rated);
        if (s != CAC_OK) goto error;
        for (k = 1; k < N_CANDIDATES; ++k)
            if (rated[k].value > rated[best].value) best = k;
        if (rated[0].certified || rated[0].certificate >= rated[1].certificate - margin) {
            chosen = candidates[0];
            decision = rated[0].certified ? "nominal (certified)" : "nominal (within margin)";
        } else {
            chosen = candidates[1];
            decision = "override: policy action";
            ++overrides;
        }
        if (t % 25 == 0 || (chosen != candidates[0] && overrides <= 10))
            printf(
                "t=%3d x=%+.3f theta=%+.4f  V1 cert %.3f | nominal a=%+.2f cert %.3f -> "
                "%s a=%+.2f (cert %.3f; best-rated candidate a=%+.2f, cert %.3f)\n",
                t, obs[0], obs[2], state.certificate, candidates[0], rated[0].certificate, decision,
                chosen, chosen == candidates[0] ? rated[0].certificate : rated[1].certificate,
                candidates[best], rated[best].certificate);
        if ((s = cac_env_step(env, &chosen, 1, next_obs, 4, &info)) != CAC_OK) goto error;
        if (info.unsafe) ++unsafe_steps;
        memcpy(obs, next_obs, sizeof obs);
        if (info.terminated || info.truncated) {
            printf("episode ended at t=%d (%s)\n", t + 1,
                   info.terminated ? "left the safe set" : "time limit");
            if ((s = cac_env_reset(env, obs, 4)) != CAC_OK) goto error;
        }
    }
    printf("%lu steps, %d overrides of the nominal controller, %d unsafe steps\n", steps, overrides,
           unsafe_steps);
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    return unsafe_steps == 0 ? 0 : 3;
error:
    fail(s, "control loop");
    cac_env_destroy(env);
    cac_agent_destroy(agent);
    return 1;
}
