// The safety runtime: cac_certify, cac_calibrate, cac_shield and the certificate file.
#include "capi/guard.h"
#include "capi/handles.h"
#include "core/common/serialize.h"
#include "core/loop/calibrate.h"
#include "core/loop/certify.h"

using cac::require_finite;
using cac::capi::agent_of;
using cac::capi::agent_to_write;
using cac::capi::AgentHold;
using cac::capi::EnvHold;
using cac::capi::guarded;
using cac::capi::require;
using cac::capi::require_len;

namespace {

cac_calibration to_c(const cac::Calibration &c) {
    cac_calibration r = {};
    r.states = c.states;
    r.horizon = c.horizon;
    r.unsafe = c.unsafe;
    r.confidence = c.confidence;
    r.threshold = c.threshold;
    r.certified = c.certified;
    r.certified_unsafe = c.certified_unsafe;
    r.risk_bound = c.risk_bound;
    r.auroc = c.auroc;
    r.epsilon = c.epsilon;
    return r;
}

}  // namespace

extern "C" {

CAC_API cac_status cac_certify(cac_agent *agent, cac_env *env, uint64_t env_steps,
                               const char *options, cac_progress_fn progress, void *user) {
    return guarded([&] {
        require(agent, "agent");
        require(env, "env");
        const AgentHold agent_hold(agent, "cac_certify", "agent");
        const EnvHold env_hold(env, "cac_certify", "env");
        cac::Agent &a = *agent->agent;
        const cac::CertifyOptions opt = cac::parse_certify_options(options, a.config().gamma);
        cac::certify(a, *env->episode, env_steps, opt, progress, user);
    });
}

CAC_API cac_status cac_calibrate(cac_agent *agent, cac_env *env, uint32_t states, uint32_t horizon,
                                 double confidence, cac_calibration *out) {
    return guarded([&] {
        require(agent, "agent");
        require(env, "env");
        const AgentHold agent_hold(agent, "cac_calibrate", "agent");
        const EnvHold env_hold(env, "cac_calibrate", "env");
        const cac::Calibration c =
            cac::calibrate(*agent->agent, *env->episode, states, horizon, confidence);
        if (out) *out = to_c(c);
    });
}

CAC_API cac_status cac_agent_calibration(const cac_agent *agent, cac_calibration *out) {
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(out, "out");
        if (!a.calibration().present)
            cac::fail(CAC_ERR_BAD_STATE, "agent: not calibrated (call cac_calibrate first)");
        *out = to_c(a.calibration());
    });
}

CAC_API cac_status cac_shield(const cac_agent *agent, const float *obs, size_t obs_len,
                              const float *nominal, size_t act_len, float *action,
                              cac_shield_info *info) {
    // The success path allocates nothing: only error messages build strings.
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(obs, "obs");
        require(nominal, "nominal");
        require(action, "action");
        require_len(obs_len, size_t(a.obs_dim()), "obs_len");
        require_len(act_len, size_t(a.act_dim()), "act_len");
        require_finite(obs, obs_len, "obs");
        require_finite(nominal, act_len, "nominal");
        float chosen[CAC_MAX_ACT_DIM];
        cac::ShieldResult r;
        a.shield(obs, nominal, chosen, &r);
        for (size_t k = 0; k < act_len; ++k) action[k] = chosen[k];
        if (info) {
            info->intervened = r.intervened ? 1 : 0;
            info->nominal_certificate = r.nominal_certificate;
            info->applied_certificate = r.applied_certificate;
        }
    });
}

CAC_API cac_status cac_agent_export(const cac_agent *agent, const char *path) {
    return guarded([&] {
        const cac::Agent &a = agent_to_write(agent, "cac_agent_export");
        require(path, "path");
        std::vector<uint8_t> bytes;
        a.export_to(bytes);
        cac::write_file_atomic(path, bytes);
    });
}

CAC_API cac_status cac_agent_is_exported(const cac_agent *agent, int *exported) {
    return guarded([&] {
        const cac::Agent &a = agent_of(agent);
        require(exported, "exported");
        *exported = a.serving() ? 1 : 0;
    });
}

}  // extern "C"
