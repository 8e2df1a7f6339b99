// cac_env_*: built-in and host-defined environments.
#include <cstring>
#include <string>

#include "capi/guard.h"
#include "capi/handles.h"
#include "sim/custom_env.h"
#include "sim/registry.h"

using cac::require_finite;
using cac::capi::copy_text_out;
using cac::capi::EnvHold;
using cac::capi::guarded;
using cac::capi::require;
using cac::capi::require_len;

namespace {

cac_env *wrap(std::unique_ptr<cac::sim::Episode> episode) {
    auto env = std::make_unique<cac_env>();
    env->obs.resize(episode->obs_dim());
    env->episode = std::move(episode);
    return env.release();
}

}  // namespace

extern "C" {

CAC_API cac_status cac_env_create(const char *name, const char *options, uint64_t seed,
                                  cac_env **out) {
    return guarded([&] {
        require(name, "name");
        require(out, "out");
        *out = wrap(cac::sim::make_builtin(name, options, seed));
    });
}

CAC_API cac_status cac_env_create_custom(const cac_env_callbacks *callbacks, void *user,
                                         cac_env **out) {
    return guarded([&] {
        require(callbacks, "callbacks");
        require(out, "out");
        // The episode seeds of a host environment come from a fixed generator seed; the host
        // sees each episode's seed in its reset callback.
        *out = wrap(std::make_unique<cac::sim::Episode>(cac::sim::make_custom_env(*callbacks, user),
                                                        0, 0.1, 0.1));
    });
}

CAC_API cac_status cac_env_dims(const cac_env *env, size_t *obs_dim, size_t *act_dim) {
    return guarded([&] {
        require(env, "env");
        require(obs_dim, "obs_dim");
        require(act_dim, "act_dim");
        *obs_dim = env->episode->obs_dim();
        *act_dim = env->episode->act_dim();
    });
}

CAC_API cac_status cac_env_reset(cac_env *env, float *obs, size_t obs_len) {
    return guarded([&] {
        require(env, "env");
        const EnvHold hold(env, "cac_env_reset", "env");
        require(obs, "obs");
        require_len(obs_len, env->episode->obs_dim(), "obs_len");
        env->episode->reset(env->obs.data());
        std::memcpy(obs, env->obs.data(), sizeof(float) * obs_len);
    });
}

CAC_API cac_status cac_env_step(cac_env *env, const float *action, size_t act_len, float *next_obs,
                                size_t obs_len, cac_step_info *info) {
    return guarded([&] {
        require(env, "env");
        const EnvHold hold(env, "cac_env_step", "env");
        require(action, "action");
        require(next_obs, "next_obs");
        require(info, "info");
        cac::sim::Episode &ep = *env->episode;
        require_len(act_len, ep.act_dim(), "act_len");
        require_len(obs_len, ep.obs_dim(), "obs_len");
        require_finite(action, act_len, "action");
        const cac::sim::StepInfo s = ep.step(action, env->obs.data());
        std::memcpy(next_obs, env->obs.data(), sizeof(float) * obs_len);
        cac_step_info r;
        r.r1 = s.r1;
        r.r2 = s.r2;
        r.barrier = s.barrier;
        r.lyapunov = s.lyapunov;
        r.terminated = s.terminated;
        r.truncated = s.truncated;
        r.unsafe = s.unsafe;
        r.collided = s.collided;
        r.goal_reached = s.goal_reached;
        *info = r;
    });
}

CAC_API cac_status cac_env_describe(const cac_env *env, char *buffer, size_t capacity,
                                    size_t *written) {
    return guarded([&] {
        require(env, "env");
        copy_text_out(env->episode->env().describe(), buffer, capacity, written);
    });
}

CAC_API cac_status cac_env_spec(const cac_env *env, char *buffer, size_t capacity,
                                size_t *written) {
    return guarded([&] {
        require(env, "env");
        copy_text_out(env->episode->spec(), buffer, capacity, written);
    });
}

CAC_API cac_status cac_env_get_state(const cac_env *env, double *state, size_t capacity,
                                     size_t *written) {
    return guarded([&] {
        require(env, "env");
        // A reading call that may run a host callback: inside a call that holds the
        // environment it goes on, else it holds it itself.
        const EnvHold hold(env, "cac_env_get_state", "env", EnvHold::kShared);
        const cac::sim::Episode &ep = *env->episode;
        const size_t n = ep.state_size();
        if (n == 0) ep.get_state(state);  // BAD_STATE, with the message saying why
        if (!state || capacity < n) {
            if (written) *written = n;
            cac::fail(CAC_ERR_BUFFER_TOO_SMALL,
                      (state ? "capacity: " + std::to_string(capacity) + " values is too small, "
                             : std::string("state is NULL: ")) +
                          std::to_string(n) + " needed");
        }
        ep.get_state(state);
        if (written) *written = n;
    });
}

CAC_API cac_status cac_env_set_state(cac_env *env, const double *state, size_t len, float *obs,
                                     size_t obs_len) {
    return guarded([&] {
        require(env, "env");
        const EnvHold hold(env, "cac_env_set_state", "env");
        require(state, "state");
        require(obs, "obs");
        cac::sim::Episode &ep = *env->episode;
        require_len(obs_len, ep.obs_dim(), "obs_len");
        // Into the staging vector, so a rejected state leaves the caller's obs alone.
        ep.set_state(state, len, env->obs.data());
        std::memcpy(obs, env->obs.data(), sizeof(float) * obs_len);
    });
}

CAC_API cac_status cac_env_set_state_callbacks(cac_env *env,
                                               const cac_env_state_callbacks *callbacks) {
    return guarded([&] {
        require(env, "env");
        cac::capi::require_free(env->holder, "cac_env_set_state_callbacks", "env");
        require(callbacks, "callbacks");
        cac::sim::set_state_callbacks(env->episode->env(), *callbacks);
    });
}

CAC_API void cac_env_destroy(cac_env *env) {
    cac::capi::destroy_handle(env);
}

}  // extern "C"
