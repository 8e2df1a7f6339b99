// The training and evaluation loops over an environment (cac_train, cac_evaluate).
#ifndef CAC_CORE_TRAINER_H
#define CAC_CORE_TRAINER_H

#include <chrono>

#include "cac/cac.h"
#include "core/rl/agent.h"
#include "sim/episode.h"

namespace cac {

// Runs `stage` for env_steps environment steps, with updates_per_step gradient steps after
// every steps_per_update-th environment step once the warm-up is over. The environment is
// reset first.
void train(Agent &agent, sim::Episode &env, int stage, uint64_t env_steps, cac_progress_fn progress,
           void *user);

// Episodes with deterministic actions.
cac_eval_result evaluate(Agent &agent, sim::Episode &env, uint32_t episodes);

// Fills the counters part of cac_train_stats from the agent.
void fill_stats(const Agent &agent, cac_train_stats *stats);
// Fills the call part: elapsed time since `started`, steps done of `total`.
void fill_call(cac_train_stats *stats, std::chrono::steady_clock::time_point started, uint64_t done,
               uint64_t total);

// Dimension check shared by train and evaluate (throws SIZE_MISMATCH).
void check_dims(const Agent &agent, const sim::Episode &env);

}  // namespace cac

#endif
