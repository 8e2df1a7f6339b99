// cac_agent_*, cac_train, cac_evaluate and the safety queries.
#include <algorithm>
#include <cstddef>
#include <cstring>

#include "capi/guard.h"
#include "capi/handles.h"
#include "core/common/serialize.h"
#include "core/loop/trainer.h"

using cac::require_finite;
using cac::capi::agent_of;
using cac::capi::agent_to_change;
using cac::capi::agent_to_write;
using cac::capi::AgentHold;
using cac::capi::copy_text_out;
using cac::capi::EnvHold;
using cac::capi::guarded;
using cac::capi::require;
using cac::capi::require_len;

namespace {

constexpr size_t kMaxObs = CAC_MAX_OBS_DIM, kMaxAct = CAC_MAX_ACT_DIM,
                 kMaxQueryRows = CAC_MAX_QUERY_ROWS;

cac_safety to_c(const cac::Safety &s) {
    cac_safety r;
    r.value = s.value;
    r.certificate = s.certificate;
    r.certified = s.certified ? 1 : 0;
    return r;
}

}  // namespace

extern "C" {

CAC_API cac_status cac_agent_create(size_t obs_dim, size_t act_dim, const char *options,
                                    uint64_t seed, cac_agent **out) {
    return guarded([&] {
        require(out, "out");
        if (obs_dim == 0 || obs_dim > kMaxObs)
            cac::fail(CAC_ERR_INVALID_ARG,
                      "obs_dim: " + std::to_string(obs_dim) + " is not in [1, 4000]");
        if (act_dim == 0 || act_dim > kMaxAct)
            cac::fail(CAC_ERR_INVALID_ARG,
                      "act_dim: " + std::to_string(act_dim) + " is not in [1, 64]");
        const cac::AgentConfig config =
            cac::parse_agent_config(options, int(obs_dim), int(act_dim));
        auto handle = std::make_unique<cac_agent>();
        handle->agent = std::make_unique<cac::Agent>(int(obs_dim), int(act_dim), config, seed);
        *out = handle.release();
    });
}

CAC_API cac_status cac_agent_set_stage(cac_agent *agent, int stage) {
    return guarded([&] { agent_to_change(agent, "cac_agent_set_stage").set_stage(stage); });
}

CAC_API cac_status cac_agent_set_options(cac_agent *agent, const char *options) {
    return guarded([&] { agent_to_change(agent, "cac_agent_set_options").set_options(options); });
}

CAC_API cac_status cac_agent_get_stage(const cac_agent *agent, int *stage) {
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(stage, "stage");
        *stage = a.stage();
    });
}

CAC_API cac_status cac_agent_dims(const cac_agent *agent, size_t *obs_dim, size_t *act_dim) {
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(obs_dim, "obs_dim");
        require(act_dim, "act_dim");
        *obs_dim = size_t(a.obs_dim());
        *act_dim = size_t(a.act_dim());
    });
}

CAC_API cac_status cac_agent_trained_env(const cac_agent *agent, char *buffer, size_t capacity,
                                         size_t *written) {
    return guarded([&] {
        // cac_train and cac_certify set it before they run host code: a reading call.
        const cac::Agent &a = agent_of(agent);
        copy_text_out(a.trained_env(), buffer, capacity, written);
    });
}

CAC_API cac_status cac_agent_act(cac_agent *agent, const float *obs, size_t obs_len,
                                 int deterministic, float *action, size_t act_len) {
    return guarded([&] {
        // A stochastic action draws from the agent's random numbers, which a call holding the
        // agent draws from too; the deterministic action only reads the actor.
        cac::Agent &a = deterministic ? agent_of(agent)
                                      : agent_to_change(agent, "cac_agent_act (deterministic=0)");
        require(obs, "obs");
        require(action, "action");
        require_len(obs_len, size_t(a.obs_dim()), "obs_len");
        require_len(act_len, size_t(a.act_dim()), "act_len");
        require_finite(obs, obs_len, "obs");
        a.act(obs, deterministic != 0, action);
    });
}

CAC_API cac_status cac_agent_observe(cac_agent *agent, const cac_transition *t) {
    return guarded([&] {
        cac::Agent &a = agent_to_change(agent, "cac_agent_observe");
        require(t, "transition");
        a.observe(cac::Transition{t->obs, t->action, t->next_obs, t->barrier, t->next_barrier,
                                  t->n_barriers, t->lyapunov, t->next_lyapunov, t->terminated != 0,
                                  t->truncated != 0});
    });
}

CAC_API cac_status cac_agent_update(cac_agent *agent, uint32_t gradient_steps) {
    return guarded([&] {
        cac::Agent &a = agent_to_change(agent, "cac_agent_update");
        // gradient_step refuses (BAD_STATE, nothing changed) while the buffer is short.
        for (uint32_t i = 0; i < gradient_steps; ++i) a.gradient_step();
        a.publish_now();
    });
}

CAC_API cac_status cac_train(cac_agent *agent, cac_env *env, int stage, uint64_t env_steps,
                             cac_progress_fn progress, void *user) {
    return guarded([&] {
        require(agent, "agent");
        require(env, "env");
        // First in the scope: a handle the host destroys from a callback is freed at its end.
        const AgentHold agent_hold(agent, "cac_train", "agent");
        const EnvHold env_hold(env, "cac_train", "env");
        cac::train(*agent->agent, *env->episode, stage, env_steps, progress, user);
    });
}

// The size of cac_train_stats in 0.1: what cac_agent_stats writes, and the least that
// cac_agent_stats_sized accepts.
constexpr size_t kStatsSize01 = offsetof(cac_train_stats, refused_steps) + sizeof(uint64_t);

CAC_API cac_status cac_agent_stats(const cac_agent *agent, cac_train_stats *out) {
    return cac_agent_stats_sized(agent, out, kStatsSize01);
}

CAC_API cac_status cac_agent_stats_sized(const cac_agent *agent, cac_train_stats *out,
                                         size_t size) {
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(out, "out");
        if (size < kStatsSize01)
            cac::fail(CAC_ERR_INVALID_ARG, "size: " + std::to_string(size) +
                                               " bytes is smaller than the 0.1 cac_train_stats (" +
                                               std::to_string(kStatsSize01) + ")");
        cac_train_stats s = {};
        cac::fill_stats(a, &s);
        std::memcpy(out, &s, std::min(size, sizeof s));
    });
}

CAC_API cac_status cac_evaluate(cac_agent *agent, cac_env *env, uint32_t episodes,
                                cac_eval_result *out) {
    return guarded([&] {
        require(agent, "agent");
        require(env, "env");
        require(out, "out");
        // It only reads the agent (deterministic actions, queries), so it may run inside a
        // call that holds the agent; it holds the agent itself otherwise, for the host code it
        // runs. The environment it steps must be free.
        const AgentHold agent_hold(agent, "cac_evaluate", "agent", AgentHold::kShared);
        const EnvHold env_hold(env, "cac_evaluate", "env");
        *out = cac::evaluate(*agent->agent, *env->episode, episodes);
    });
}

CAC_API cac_status cac_agent_save(const cac_agent *agent, const char *path) {
    return guarded([&] {
        const cac::Agent &a = agent_to_write(agent, "cac_agent_save");
        require(path, "path");
        std::vector<uint8_t> bytes;
        a.save(bytes);
        cac::write_file_atomic(path, bytes);
    });
}

CAC_API cac_status cac_agent_load(const char *path, cac_agent **out) {
    return guarded([&] {
        require(path, "path");
        require(out, "out");
        const std::vector<uint8_t> file = cac::read_file(path);
        auto handle = std::make_unique<cac_agent>();
        handle->agent = cac::Agent::load_file(file);
        *out = handle.release();
    });
}

CAC_API void cac_agent_destroy(cac_agent *agent) {
    cac::capi::destroy_handle(agent);
}

CAC_API cac_status cac_query_safety(const cac_agent *agent, const float *obs, size_t obs_len,
                                    const float *action, size_t act_len, cac_safety *out) {
    return cac_query_safety_batch(agent, 1, obs, obs_len, action, act_len, out);
}

CAC_API cac_status cac_query_safety_batch(const cac_agent *agent, size_t n, const float *obs,
                                          size_t obs_len, const float *actions, size_t act_len,
                                          cac_safety *out) {
    // The success path allocates nothing: only error messages build strings.
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(obs, "obs");
        require(out, "out");
        if (n == 0 || n > kMaxQueryRows)
            cac::fail(CAC_ERR_INVALID_ARG, "n: " + std::to_string(n) + " is not in [1, 4096]");
        require_len(obs_len, size_t(a.obs_dim()), "obs_len");
        if (actions) {
            require_len(act_len, size_t(a.act_dim()), "act_len");
            require_finite(actions, n * act_len, "action");
        } else if (act_len != 0) {
            cac::fail(CAC_ERR_SIZE_MISMATCH,
                      "act_len must be 0 when action is NULL, not " + std::to_string(act_len));
        }
        require_finite(obs, n * obs_len, "obs");
        cac::Safety rows[64];
        for (size_t start = 0; start < n; start += 64) {
            const size_t m = std::min<size_t>(64, n - start);
            a.query_safety(m, obs + start * obs_len, actions ? actions + start * act_len : nullptr,
                           rows);
            for (size_t j = 0; j < m; ++j) out[start + j] = to_c(rows[j]);
        }
    });
}

}  // extern "C"
