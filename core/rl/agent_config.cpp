#include "core/rl/agent_config.h"

#include <cmath>

#include "core/common/error.h"
#include "core/common/options.h"
#include "core/rl/agent_options.h"

namespace cac {

double AgentConfig::v_max() const {
    const double per_step = tradeoff ? tradeoff_x : 1.0;
    if (timelimit_terminal)
        return per_step * (1.0 - std::pow(gamma, double(max_steps))) / (1.0 - gamma);
    return per_step / (1.0 - gamma);
}

double AgentConfig::navigation_lyapunov(double l) const {
    if (lyapunov_power == 1.0) return l;
    return l > 0.0 ? std::pow(l, lyapunov_power) : 0.0;
}

bool AgentConfig::has_auto_keys() const {
    return obs_scale_auto || unsafe_terminal_lyapunov_auto || lyapunov_power_auto ||
           lr_actor_stage2_decay_auto || stage2_gate_auto;
}

double AgentConfig::stage2_actor_rate(uint64_t stage2_steps) const {
    if (lr_actor_stage2_decay <= 0) return lr_actor_stage2;
    const double left = 1.0 - double(stage2_steps) / double(lr_actor_stage2_decay);
    return left > 0.0 ? lr_actor_stage2 * left : 0.0;
}

AgentConfig parse_agent_config(const char *text, int obs_dim, int act_dim) {
    Options o(text);
    AgentConfig c;
    for (const AgentOption &spec : agent_options())
        spec.read(OptionReader{spec, o, c, obs_dim, act_dim});
    o.finish();
    c.canonical = o.canonical();
    // Files store the options with their weights and read at most this much back.
    if (c.canonical.size() > kMaxOptionsBytes)
        fail(CAC_ERR_INVALID_ARG, "options: " + std::to_string(c.canonical.size()) +
                                      " bytes in canonical form, more than the " +
                                      std::to_string(kMaxOptionsBytes) + " a file holds");
    return c;
}

AgentConfig changed_agent_config(const AgentConfig &current, const char *overrides, int obs_dim,
                                 int act_dim) {
    std::string list;
    for (const AgentOption &spec : agent_options())
        if (spec.live) list += std::string(list.empty() ? "" : ", ") + spec.key;
    for (const std::string &key : Options(overrides).keys()) {
        bool ok = false;
        for (const AgentOption &spec : agent_options()) ok = ok || (spec.live && key == spec.key);
        if (!ok)
            fail(CAC_ERR_INVALID_ARG, "options: key '" + key +
                                          "' cannot change after the agent is created "
                                          "(these can: " +
                                          list + ")");
    }
    return parse_agent_config(Options::merged(current.canonical, overrides).c_str(), obs_dim,
                              act_dim);
}

}  // namespace cac
