/* A host's own system for examples/custom_env.c and examples/push_loop.c: a cart on a rail
 * between two walls (a 1-D double integrator), written by the host, not by the library.
 *
 *   state     position p in metres (walls at -1 and +1) and velocity v in m/s
 *   action    a in [-1, 1], the acceleration in m/s^2 (the library's actions are in [-1, 1])
 *   dynamics  v += a dt, p += v dt, with dt = 0.05 s; an episode lasts at most 200 steps
 *   goal      rest at p = 0.8, close to the right wall: |p - 0.8| < 0.1 and |v| < 0.1
 *
 * What the library needs from it, besides the observation (p, v):
 *
 *   barriers  h_i(s), each >= 0 exactly on the safe set. At full braking the cart stops
 *             within v^2 / 2 of where it is, so the states from which no wall can be hit are
 *                 h_1 = 1 - p - max(v, 0)^2 / 2     (the right wall)
 *                 h_2 = 1 + p - max(-v, 0)^2 / 2    (the left wall)
 *             From the stored barrier values the agent computes its safety reward
 *             r1 = (1/k) sum_i exp(min(h_i(s') + (alpha0 - 1) h_i(s), 0)) (docs/method.md).
 *   Lyapunov  l(s) >= 0, zero at the goal and falling on the way to it:
 *                 l = (p - 0.8)^2 + v^2 / 4
 *             From it the navigation reward r2 = -max(l(s') + (beta0 - 1) l(s), 0).
 *
 * An episode ends (terminated) when the cart leaves the safe set: from there a wall can no
 * longer be avoided. C99, no state outside the struct. */
#ifndef CAC_EXAMPLES_DOUBLE_INTEGRATOR_H
#define CAC_EXAMPLES_DOUBLE_INTEGRATOR_H

#include <stdint.h>

#define DI_OBS 2
#define DI_ACT 1
#define DI_BARRIERS 2
#define DI_MAX_STEPS 200
#define DI_DT 0.05
#define DI_TARGET 0.8

typedef struct double_integrator {
    double p, v;
    unsigned steps;
    uint64_t salt; /* the host's own seed, mixed into every reset's */
} double_integrator;

/* A uniform number in [lo, hi) from a 64-bit state (splitmix64). */
static inline double di_uniform(uint64_t *state, double lo, double hi) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return lo + (hi - lo) * (double)(z >> 11) / 9007199254740992.0;
}

static inline double di_max0(double x) {
    return x > 0 ? x : 0;
}

/* Observation, barriers and Lyapunov value of the current state. */
static inline void di_observe(const double_integrator *d, float *obs, float *barrier,
                              float *lyapunov) {
    obs[0] = (float)d->p;
    obs[1] = (float)d->v;
    barrier[0] = (float)(1 - d->p - 0.5 * di_max0(d->v) * di_max0(d->v));
    barrier[1] = (float)(1 + d->p - 0.5 * di_max0(-d->v) * di_max0(-d->v));
    *lyapunov = (float)((d->p - DI_TARGET) * (d->p - DI_TARGET) + 0.25 * d->v * d->v);
}

/* A new episode: p uniform in [-0.8, 0.8], v in [-0.3, 0.3], all inside the safe set. */
static inline void di_reset(double_integrator *d, uint64_t seed, float *obs, float *barrier,
                            float *lyapunov) {
    uint64_t state = seed ^ (d->salt * 0xD1B54A32D192ED03ULL);
    d->p = di_uniform(&state, -0.8, 0.8);
    d->v = di_uniform(&state, -0.3, 0.3);
    d->steps = 0;
    di_observe(d, obs, barrier, lyapunov);
}

/* One step under action a (clipped to [-1, 1]). Returns 1 when the step left the safe set
 * (the episode terminates); *at_goal says whether the cart rests at the goal. */
static inline int di_step(double_integrator *d, float a, float *obs, float *barrier,
                          float *lyapunov, int *at_goal) {
    const double u = a > 1 ? 1 : (a < -1 ? -1 : (double)a);
    d->v += u * DI_DT;
    d->p += d->v * DI_DT;
    ++d->steps;
    di_observe(d, obs, barrier, lyapunov);
    *at_goal = d->p - DI_TARGET < 0.1 && DI_TARGET - d->p < 0.1 && d->v < 0.1 && d->v > -0.1;
    return barrier[0] < 0 || barrier[1] < 0;
}

#endif
