#include "core/agent_config.h"

#include <cmath>

#include "core/error.h"
#include "core/half.h"
#include "core/options.h"

namespace cac {
namespace {

// "zero" | "none" | "dot:DELTA" | "cos:DELTA"
RestrictConfig parse_restrict(const std::string &text) {
    RestrictConfig r;
    const size_t colon = text.find(':');
    const std::string mode = text.substr(0, colon);
    if (colon == std::string::npos) {
        if (mode == "zero") return r;
        if (mode == "none") {
            r.mode = RestrictMode::None;
            return r;
        }
    } else if (mode == "dot" || mode == "cos") {
        // A malformed or out-of-range DELTA falls through to the message naming 'restrict'.
        try {
            Options sub(("d=" + text.substr(colon + 1)).c_str(), "options");
            r.mode = mode == "dot" ? RestrictMode::Dot : RestrictMode::Cos;
            r.delta = sub.get_double("d", 0.0, 0.0, mode == "dot" ? 1e30 : 0.999999);
            return r;
        } catch (const Error &) {
        }
    }
    fail(CAC_ERR_INVALID_ARG, "options: key 'restrict': '" + text +
                                  "' is not zero, none, dot:DELTA (DELTA >= 0) or cos:DELTA "
                                  "(0 <= DELTA < 1)");
}

// query_precision=auto: a batch-1 query reads every inner weight of both twins, and once
// those pass kAutoHalfBytes in float they no longer stay in a core's L2 (1 MB here) beside
// everything else, so each query streams them from L3. Half of them fit. Below it the float
// weights stay cached and half would only add the conversion (2x256 critics: 3.35 us in
// float, 3.39 in half at batch 1). A build without the vector half paths stays float.
constexpr int64_t kAutoHalfBytes = int64_t(512) * 1024;

bool half_pays(const std::vector<int> &critic_hidden) {
    if (!half_products_vectorized()) return false;
    int64_t inner = 0;  // weights of the hidden-to-hidden layers of one network
    for (size_t i = 1; i < critic_hidden.size(); ++i)
        inner += int64_t(critic_hidden[i - 1]) * critic_hidden[i];
    return 2 * inner * int64_t(sizeof(float)) > kAutoHalfBytes;
}

}  // namespace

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

double AgentConfig::stage2_actor_rate(uint64_t stage2_steps) const {
    if (lr_actor_stage2_decay <= 0) return lr_actor_stage2;
    const double left = 1.0 - double(stage2_steps) / double(lr_actor_stage2_decay);
    return left > 0.0 ? lr_actor_stage2 * left : 0.0;
}

AgentConfig parse_agent_config(const char *text, int obs_dim, int act_dim) {
    Options o(text);
    AgentConfig c;
    const std::string scale = o.get_string("obs_scale", "auto");
    c.obs_scale_auto = scale == "auto";
    if (scale != "auto" && scale != "none") {
        // The list is checked under its own key, so a message names obs_scale.
        Options list(("obs_scale=" + scale).c_str());
        c.obs_scale = list.get_double_list("obs_scale", {}, obs_dim, obs_dim, -1e6, 1e6);
    }
    c.actor_hidden = o.get_int_list("actor_hidden", c.actor_hidden, 1, 8, 1, CAC_MAX_HIDDEN_WIDTH);
    c.critic_hidden =
        o.get_int_list("critic_hidden", c.critic_hidden, 1, 8, 1, CAC_MAX_HIDDEN_WIDTH);
    c.gamma = o.get_double("gamma", c.gamma, 1e-6, 0.999999);
    if (!(c.gamma < 1.0)) fail(CAC_ERR_INVALID_ARG, "options: key 'gamma' must be below 1");
    c.tau = o.get_double("tau", c.tau, 1e-9, 1.0);
    c.batch = int(o.get_int("batch", c.batch, 1, 65536));
    c.buffer = o.get_int("buffer", c.buffer, 1, int64_t(1) << 31);
    if (c.buffer < c.batch)
        fail(CAC_ERR_INVALID_ARG, "options: key 'buffer' must be at least 'batch'");
    c.warmup = o.get_int("warmup", c.warmup, 0, int64_t(1) << 40);
    c.updates_per_step = int(o.get_int("updates_per_step", c.updates_per_step, 0, 1000));
    c.steps_per_update = int(o.get_int("steps_per_update", c.steps_per_update, 1, 1000));
    c.lr_actor = o.get_double("lr_actor", c.lr_actor, 0.0, 1.0);
    c.lr_actor_stage2 = o.get_double("lr_actor_stage2", c.lr_actor, 0.0, 1.0);
    c.lr_actor_stage2_decay =
        o.get_int("lr_actor_stage2_decay", c.lr_actor_stage2_decay, 0, int64_t(1) << 40);
    c.lr_critic = o.get_double("lr_critic", c.lr_critic, 0.0, 1.0);
    c.lr_alpha = o.get_double("lr_alpha", c.lr_alpha, 0.0, 1.0);
    c.alpha_init = o.get_double("alpha_init", c.alpha_init, 1e-8, 1e4);
    c.target_entropy = o.get_double("target_entropy", -double(act_dim), -1e4, 1e4);
    c.alpha0 = o.get_double("alpha0", c.alpha0, 1e-9, 0.999999999);
    c.beta0 = o.get_double("beta0", c.beta0, 1e-9, 0.999999999);
    // At most 4, so that l^POWER stays finite in float for any l below 1e9.
    c.lyapunov_power = o.get_double("lyapunov_power", c.lyapunov_power, 0.05, 4.0);
    c.restrict = parse_restrict(o.get_string("restrict", "zero"));
    const std::string space = o.get_string("restrict_space", "step");
    if (space != "step" && space != "gradient")
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'restrict_space': '" + space + "' is not step or gradient");
    c.restrict_step = space == "step";
    const std::string check = o.get_string("restrict_check", "stage1");
    if (check != "stage1" && check != "step" && check != "none")
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'restrict_check': '" + check + "' is not stage1, step or none");
    c.restrict_check = check == "stage1" ? RestrictCheck::Stage1
                       : check == "step" ? RestrictCheck::Step
                                         : RestrictCheck::None;
    c.restrict_tolerance = o.get_double("restrict_tolerance", c.restrict_tolerance, 0.0, 1.0);
    c.restrict_backtracks = int(o.get_int("restrict_backtracks", c.restrict_backtracks, 0, 30));
    c.stage2_critic_warmup = o.get_int("stage2_critic_warmup", 0, 0, int64_t(1) << 40);
    c.unsafe_terminal_value = o.get_bool("unsafe_terminal_value", c.unsafe_terminal_value);
    const std::string stay = o.get_string("unsafe_terminal_lyapunov", "auto");
    c.unsafe_terminal_lyapunov_auto = stay == "auto";
    if (!c.unsafe_terminal_lyapunov_auto) {
        Options value(("unsafe_terminal_lyapunov=" + stay).c_str());
        c.unsafe_terminal_lyapunov = value.get_double("unsafe_terminal_lyapunov", -1.0, -1.0, 1e12);
    }
    c.safe_termination_bootstraps =
        o.get_bool("safe_termination_bootstraps", c.safe_termination_bootstraps);
    c.stage2_fixed_alpha = o.get_bool("stage2_fixed_alpha", c.stage2_fixed_alpha);
    const std::string sta = o.get_string("safety_target_action", "mean");
    if (sta != "sample" && sta != "mean")
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'safety_target_action': '" + sta + "' is not sample or mean");
    c.safety_target_mean = sta == "mean";
    const std::string g1 = o.get_string("safety_gradient", "loss");
    if (g1 != "loss" && g1 != "critic")
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'safety_gradient': '" + g1 + "' is not loss or critic");
    c.g1_critic_only = g1 == "critic";
    const std::string reward = o.get_string("reward", "cac");
    if (reward.rfind("tradeoff:", 0) == 0) {
        Options sub(("x=" + reward.substr(9)).c_str(), "options");
        c.tradeoff = true;
        try {
            c.tradeoff_x = sub.get_double("x", 0.5, 0.0, 1.0);
        } catch (const Error &) {
            fail(CAC_ERR_INVALID_ARG,
                 "options: key 'reward': '" + reward + "' needs X in [0, 1] (tradeoff:X)");
        }
    } else if (reward != "cac") {
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'reward': '" + reward + "' is not cac or tradeoff:X");
    }
    c.epsilon = o.get_double("epsilon", c.epsilon, 0.0, 1.0);
    const std::string precision = o.get_string("query_precision", "auto");
    if (precision != "float" && precision != "half" && precision != "auto")
        fail(CAC_ERR_INVALID_ARG,
             "options: key 'query_precision': '" + precision + "' is not float, half or auto");
    c.query_half = precision == "half" || (precision == "auto" && half_pays(c.critic_hidden));
    c.backup_entropy = o.get_bool("backup_entropy", c.backup_entropy);
    c.timelimit_terminal = o.get_bool("timelimit_terminal", c.timelimit_terminal);
    c.max_steps = o.get_int("max_steps", c.max_steps, 1, int64_t(1) << 40);
    c.threads = int(o.get_int("threads", c.threads, 1, 64));
    c.progress_every = o.get_int("progress_every", c.progress_every, 1, int64_t(1) << 40);
    c.publish_every = o.get_int("publish_every", c.publish_every, 1, int64_t(1) << 40);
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
    static const char *const kChangeable[] = {"restrict",
                                              "lr_actor_stage2",
                                              "lr_actor_stage2_decay",
                                              "restrict_space",
                                              "stage2_critic_warmup",
                                              "stage2_fixed_alpha",
                                              "safety_gradient",
                                              "unsafe_terminal_value",
                                              "unsafe_terminal_lyapunov",
                                              "epsilon",
                                              "query_precision",
                                              "updates_per_step",
                                              "steps_per_update",
                                              "progress_every",
                                              "safe_termination_bootstraps",
                                              "publish_every",
                                              "restrict_check",
                                              "restrict_tolerance",
                                              "restrict_backtracks"};
    std::string list;
    for (const char *k : kChangeable) list += std::string(list.empty() ? "" : ", ") + k;
    for (const std::string &key : Options(overrides).keys()) {
        bool ok = false;
        for (const char *k : kChangeable) ok = ok || key == k;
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
