#include "core/rl/agent_options.h"

#include <cmath>
#include <cstdlib>

#include "cac/cac.h"
#include "core/common/error.h"
#include "core/nn/half.h"

namespace cac {
namespace {

constexpr double kBig = 1e12;
constexpr double kSteps = double(int64_t(1) << 40);
// The gate's start states are held for a whole cac_train call.
constexpr double kMaxGateEpisodes = 4096;

// "zero" | "none" | "dot:DELTA" | "cos:DELTA"
RestrictConfig parse_restrict(const OptionReader &r, const std::string &text) {
    RestrictConfig out;
    const size_t colon = text.find(':');
    const std::string mode = text.substr(0, colon);
    if (colon == std::string::npos) {
        if (mode == "zero") return out;
        if (mode == "none") {
            out.mode = RestrictMode::None;
            return out;
        }
    } else if (mode == "dot" || mode == "cos") {
        // A malformed or out-of-range DELTA falls through to the message naming the key.
        try {
            Options sub(("d=" + text.substr(colon + 1)).c_str(), "options");
            out.mode = mode == "dot" ? RestrictMode::Dot : RestrictMode::Cos;
            out.delta = sub.get_double("d", 0.0, 0.0, mode == "dot" ? 1e30 : 0.999999);
            return out;
        } catch (const Error &) {
        }
    }
    r.bad(text, "zero, none, dot:DELTA (DELTA >= 0) or cos:DELTA (0 <= DELTA < 1)");
}

// query_precision=auto: a batch-1 query reads every inner weight of both twins, and once
// those pass kAutoHalfBytes in float they no longer stay in a core's L2 beside everything
// else, so each query streams them from L3; half of them fit (docs/performance.md). A build
// without the vector half paths stays float.
constexpr int64_t kAutoHalfBytes = int64_t(512) * 1024;

bool half_pays(const std::vector<int> &critic_hidden) {
    if (!half_products_vectorized()) return false;
    int64_t inner = 0;  // weights of the hidden-to-hidden layers of one network
    for (size_t i = 1; i < critic_hidden.size(); ++i)
        inner += int64_t(critic_hidden[i - 1]) * critic_hidden[i];
    return 2 * inner * int64_t(sizeof(float)) > kAutoHalfBytes;
}

// One of `choices` (a|b|c); the message lists them.
std::string choice(const OptionReader &r, const char *choices) {
    const std::string v = r.text(), all = choices;
    size_t start = 0;
    while (start <= all.size()) {
        const size_t bar = all.find('|', start);
        const std::string item =
            all.substr(start, bar == std::string::npos ? std::string::npos : bar - start);
        if (v == item) return v;
        if (bar == std::string::npos) break;
        start = bar + 1;
    }
    r.bad(v, choices);
}

std::vector<AgentOption> build_table() {
    using R = const OptionReader &;
    // key, default, type, lo, hi, live, experimental, since, before, doc, reader
    return {
        {"actor_hidden", "256,256", "list", 1, CAC_MAX_HIDDEN_WIDTH, false, false, 1, nullptr,
         "actor hidden widths (ReLU), 1 to 8 layers", [](R r) { r.c.actor_hidden = r.int_list(); }},
        {"critic_hidden", "256,256", "list", 1, CAC_MAX_HIDDEN_WIDTH, false, false, 1, nullptr,
         "critic hidden widths (ReLU), 1 to 8 layers",
         [](R r) { r.c.critic_hidden = r.int_list(); }},
        {"obs_scale", "auto", "auto, none or obs_dim numbers", -1e6, 1e6, false, false, 3, "none",
         "factors applied to observations before the networks; auto: the built-in "
         "environment's own, taken at the first cac_train of an agent with no data",
         [](R r) {
             const std::string v = r.text();
             r.c.obs_scale_auto = v == "auto";
             r.c.obs_scale.clear();
             if (v == "auto" || v == "none") return;
             Options list(("obs_scale=" + v).c_str());
             r.c.obs_scale =
                 list.get_double_list("obs_scale", {}, r.obs_dim, r.obs_dim, r.spec.lo, r.spec.hi);
         }},
        {"gamma", "0.99", "number", 1e-6, 0.999999, false, false, 1, nullptr, "discount, below 1",
         [](R r) { r.c.gamma = r.number(); }},
        {"tau", "0.005", "number", 1e-9, 1.0, false, false, 1, nullptr,
         "Polyak rate of the target critics", [](R r) { r.c.tau = r.number(); }},
        {"batch", "256", "int", 1, 65536, false, false, 1, nullptr, "minibatch size",
         [](R r) { r.c.batch = int(r.integer()); }},
        {"buffer", "1000000", "int", 1, double(int64_t(1) << 31), false, false, 1, nullptr,
         "replay capacity in transitions, at least batch",
         [](R r) {
             r.c.buffer = r.integer();
             if (r.c.buffer < r.c.batch) r.bad(std::to_string(r.c.buffer), "at least 'batch'");
         }},
        {"warmup", "1000", "int", 0, kSteps, false, false, 1, nullptr,
         "uniform-random actions before the policy acts and transitions before gradient steps",
         [](R r) { r.c.warmup = r.integer(); }},
        {"updates_per_step", "1", "int", 0, 1000, true, false, 1, nullptr,
         "gradient steps of cac_train at each update point",
         [](R r) { r.c.updates_per_step = int(r.integer()); }},
        {"steps_per_update", "1", "int", 1, 1000, true, false, 1, nullptr,
         "environment steps of cac_train between update points (over the agent's life)",
         [](R r) { r.c.steps_per_update = int(r.integer()); }},
        {"lr_actor", "0.0003", "number", 0, 1, false, false, 1, nullptr, "Adam rate of the actor",
         [](R r) { r.c.lr_actor = r.number(); }},
        {"lr_actor_stage2", "lr_actor", "number", 0, 1, true, false, 1, nullptr,
         "Adam rate of the actor in stage 2 (its own moments)",
         [](R r) { r.c.lr_actor_stage2 = r.number(r.c.lr_actor); }},
        {"lr_actor_stage2_decay", "auto", "auto or int", 0, kSteps, true, true, 1, nullptr,
         "if > 0, the stage-2 rate falls linearly to 0 over this many stage-2 gradient steps; "
         "auto: the built-in environment's (cartpole 200000, else 0), taken at cac_train",
         [](R r) {
             r.c.lr_actor_stage2_decay_auto = r.integer_or_auto(0, &r.c.lr_actor_stage2_decay);
         }},
        {"stage2_gate", "auto", "auto or int", 0, kMaxGateEpisodes, true, true, 4, "0",
         "if > 0, cac_train's stage-2 safety gate: test episodes of the deterministic policy "
         "every stage2_gate_every steps; an actor that keeps fewer safe than the last accepted "
         "one is put back; auto: the built-in environment's (cartpole 50, else 0)",
         [](R r) { r.c.stage2_gate_auto = r.integer_or_auto(0, &r.c.stage2_gate); }},
        {"stage2_gate_every", "2000", "int", 1, kSteps, true, true, 4, "2000",
         "environment steps of cac_train between the stage-2 gate's tests",
         [](R r) { r.c.stage2_gate_every = r.integer(); }},
        {"stage2_gate_goal", "0", "0/1", 0, 1, true, true, 4, "0",
         "1: the stage-2 gate also puts back an actor as safe as the accepted one that ends "
         "fewer test episodes at the goal",
         [](R r) { r.c.stage2_gate_goal = r.flag(); }},
        {"stage2_gate_failure", "unsafe", "unsafe|collision", 0, 0, true, true, 4, "unsafe",
         "what fails a stage-2 gate test episode: a step out of the safe set or a collision "
         "(unsafe), or only an ending that collision_rate counts, a collision or a termination "
         "out of the safe set (collision)",
         [](R r) {
             r.c.stage2_gate_failure = choice(r, "unsafe|collision") == "collision"
                                           ? GateFailure::Collision
                                           : GateFailure::Unsafe;
         }},
        {"stage2_gate_temperature", "keep", "keep|restore", 0, 0, true, true, 4, "keep",
         "what the stage-2 gate does with the entropy temperature when it puts an actor back: "
         "leave it as training moved it (keep), or put it back with the actor (restore)",
         [](R r) { r.c.stage2_gate_restore_temperature = choice(r, "keep|restore") == "restore"; }},
        {"stage2_gate_floor", "none", "none|stage1", 0, 0, true, true, 4, "none",
         "stage1: whenever the stage-2 gate draws start states it also tests the stage-1 actor "
         "on them and puts it back if it keeps more safe than the actor it was given; none: off",
         [](R r) { r.c.stage2_gate_floor_stage1 = choice(r, "none|stage1") == "stage1"; }},
        {"stage2_gate_redraw", "0", "int", 0, kSteps, true, true, 4, "0",
         "if > 0, the stage-2 gate draws new start states, and measures the accepted actor on "
         "them again, after this many tests; 0: once per cac_train call",
         [](R r) { r.c.stage2_gate_redraw = r.integer(); }},
        {"stage2_gate_backtracks", "0", "int", 0, 8, true, true, 4, "0",
         "if > 0, an actor the stage-2 gate would put back is first tried again at half its "
         "step from the accepted one, then a quarter, up to this many halvings; the first that "
         "passes is accepted, with the optimizer as training left it; 0: put back at once",
         [](R r) { r.c.stage2_gate_backtracks = r.integer(); }},
        {"lr_critic", "0.0003", "number", 0, 1, false, false, 1, nullptr,
         "Adam rate of the critics", [](R r) { r.c.lr_critic = r.number(); }},
        {"lr_alpha", "0.0003", "number", 0, 1, false, false, 1, nullptr,
         "Adam rate of the entropy temperature", [](R r) { r.c.lr_alpha = r.number(); }},
        {"alpha_init", "1", "number", 1e-8, 1e4, false, false, 1, nullptr,
         "initial entropy temperature", [](R r) { r.c.alpha_init = r.number(); }},
        {"target_entropy", "-act_dim", "number", -1e4, 1e4, false, false, 1, nullptr,
         "target entropy of the automatic temperature",
         [](R r) { r.c.target_entropy = r.number(-double(r.act_dim)); }},
        {"alpha0", "0.1", "number", 1e-9, 0.999999999, false, false, 1, nullptr,
         "barrier decay rate of the safety reward (paper Eq. 4)",
         [](R r) { r.c.alpha0 = r.number(); }},
        {"beta0", "0.1", "number", 1e-9, 0.999999999, false, false, 1, nullptr,
         "Lyapunov decay rate of the navigation reward (paper Eq. 5)",
         [](R r) { r.c.beta0 = r.number(); }},
        // At most 4, so that l^POWER stays finite in float for any l below 1e9.
        {"lyapunov_power", "auto", "auto or number", 0.05, 4.0, false, true, 1, nullptr,
         "the navigation rewards see l^POWER instead of l; auto: the built-in environment's "
         "(cartpole 0.5, auv_pool 1), taken like obs_scale",
         [](R r) { r.c.lyapunov_power_auto = r.number_or_auto(1.0, &r.c.lyapunov_power); }},
        {"restrict", "zero", "zero|none|dot:DELTA|cos:DELTA", 0, 0, true, false, 1, nullptr,
         "stage-2 actor direction: e.g1 >= 0 (paper Eq. 10), unrestricted, e.g1 >= DELTA, or "
         "cos(e, g1) >= DELTA",
         [](R r) { r.c.restrict = parse_restrict(r, r.text()); }},
        {"restrict_space", "step", "step|gradient", 0, 0, true, true, 1, nullptr,
         "the restriction acts on the Adam step of g2 (step) or on the raw gradients",
         [](R r) {
             r.c.restrict_space = choice(r, "step|gradient") == "step" ? RestrictSpace::Step
                                                                       : RestrictSpace::Gradient;
         }},
        {"restrict_check", "stage1", "stage1|step|drift|none", 0, 0, true, false, 3, "none",
         "what a stage-2 step keeps on its batch (docs/stage2-step.md); drift: a bound on the "
         "fall since stage 1 over the whole stage (experimental); none: the first-order rule "
         "alone",
         [](R r) {
             const std::string v = choice(r, "stage1|step|drift|none");
             r.c.restrict_check = v == "stage1"  ? RestrictCheck::Stage1
                                  : v == "step"  ? RestrictCheck::Step
                                  : v == "drift" ? RestrictCheck::Drift
                                                 : RestrictCheck::None;
         }},
        {"restrict_tolerance", "0.001", "number", 0, 1, true, true, 3, "0.001",
         "allowed fall of the batch's safety in a stage-2 step, as a fraction of V_max "
         "(restrict_check=drift: of its fall since stage 1, divided by 1 - gamma)",
         [](R r) { r.c.restrict_tolerance = r.number(); }},
        {"restrict_trust", "0", "number", 0, 2, true, true, 3, "0",
         "if > 0, a stage-2 step is also halved until the batch's RMS distance of pi_det from "
         "the stage-1 policy is at most this (docs/stage2-step.md); 0: off",
         [](R r) { r.c.restrict_trust = r.number(); }},
        {"restrict_anchor", "0", "number", 0, 1e9, true, true, 3, "0",
         "if > 0, the stage-2 actor loss adds this times the batch's mean squared distance of "
         "pi_det from the stage-1 policy (docs/stage2-step.md); 0: off",
         [](R r) { r.c.restrict_anchor = r.number(); }},
        {"restrict_backtracks", "6", "int", 0, 30, true, true, 3, "6",
         "halvings of a stage-2 step before it is not taken",
         [](R r) { r.c.restrict_backtracks = int(r.integer()); }},
        {"stage2_critic_warmup", "0", "int", 0, kSteps, true, true, 1, nullptr,
         "first stage-2 gradient steps that train only the critics",
         [](R r) { r.c.stage2_critic_warmup = r.integer(); }},
        {"unsafe_terminal_value", "1", "0/1", 0, 1, true, true, 1, nullptr,
         "an unsafe ending's navigation target adds the return of staying there forever",
         [](R r) { r.c.unsafe_terminal_value = r.flag(); }},
        {"unsafe_terminal_lyapunov", "auto", "auto or number", -1, kBig, true, true, 1, nullptr,
         "the l of that return: -1 l(s'), >= 0 this value, auto the environment's largest l "
         "over its safe set",
         [](R r) {
             r.c.unsafe_terminal_lyapunov_auto =
                 r.number_or_auto(-1.0, &r.c.unsafe_terminal_lyapunov);
         }},
        {"safe_termination_bootstraps", "1", "0/1", 0, 1, true, true, 3, "0",
         "the safety critic bootstraps at a termination in a safe state (a goal)",
         [](R r) { r.c.safe_termination_bootstraps = r.flag(); }},
        {"stage2_fixed_alpha", "0", "0/1", 0, 1, true, true, 1, nullptr,
         "keep stage 1's entropy temperature through stage 2",
         [](R r) { r.c.stage2_fixed_alpha = r.flag(); }},
        {"safety_target_action", "mean", "mean|sample", 0, 0, false, true, 1, nullptr,
         "next action of the safety critic's target: deterministic (mean) or sampled (SAC's)",
         [](R r) {
             r.c.safety_target_action = choice(r, "sample|mean") == "mean"
                                            ? SafetyTargetAction::Mean
                                            : SafetyTargetAction::Sample;
         }},
        {"safety_gradient", "loss", "loss|critic", 0, 0, true, true, 1, nullptr,
         "g1 of the restriction: grad J1 (loss) or grad E[-min Q1] without the entropy term",
         [](R r) {
             r.c.safety_gradient = choice(r, "loss|critic") == "critic" ? SafetyGradient::Critic
                                                                        : SafetyGradient::Loss;
         }},
        {"restrict_critic", "live", "live|frozen", 0, 0, true, true, 1, nullptr,
         "the safety critic of the stage-2 restriction and step check: the training one "
         "(live) or a copy frozen when stage 2 begins or the key is set in it "
         "(docs/stage2-step.md)",
         [](R r) {
             r.c.restrict_critic = choice(r, "live|frozen") == "frozen" ? RestrictCritic::Frozen
                                                                        : RestrictCritic::Live;
         }},
        {"reward", "cac", "cac|tradeoff:X", 0, 1, false, false, 1, nullptr,
         "two critics (cac) or one on X r1 + (1 - X) r2 (the trade-off baseline)",
         [](R r) {
             const std::string v = r.text();
             r.c.tradeoff = false;
             if (v == "cac") return;
             if (v.rfind("tradeoff:", 0) == 0) {
                 try {
                     Options sub(("x=" + v.substr(9)).c_str(), "options");
                     r.c.tradeoff_x = sub.get_double("x", 0.5, r.spec.lo, r.spec.hi);
                     r.c.tradeoff = true;
                     return;
                 } catch (const Error &) {
                 }
             }
             r.bad(v, "cac or tradeoff:X with X in [0, 1]");
         }},
        {"epsilon", "0.05", "number", 0, 1, true, false, 1, nullptr,
         "certified means certificate >= 1 - epsilon until cac_calibrate sets a threshold",
         [](R r) { r.c.epsilon = r.number(); }},
        {"shield_margin", "0", "number", 0, 1, true, true, 3, "0",
         "cac_shield applies an action other than the policy's only when its certificate is at "
         "least the certified threshold plus this; 0: the threshold",
         [](R r) { r.c.shield_margin = r.number(); }},
        {"shield_gate", "action", "action|state", 0, 0, true, true, 3, "action",
         "cac_shield keeps an action other than the policy's when its Q1 is certified (action) "
         "or only where the state's V1 is certified too (state)",
         [](R r) {
             r.c.shield_gate =
                 choice(r, "action|state") == "state" ? ShieldGate::State : ShieldGate::Action;
         }},
        {"query_precision", "auto", "auto|float|half", 0, 0, true, false, 3, "float",
         "how safety queries read the critic's inner weights; auto: half where that pays",
         [](R r) {
             const std::string v = choice(r, "float|half|auto");
             const bool half = v == "half" || (v == "auto" && half_pays(r.c.critic_hidden));
             r.c.query_precision = half ? QueryPrecision::Half : QueryPrecision::Float;
         }},
        {"backup_entropy", "0", "0/1", 0, 1, false, true, 1, nullptr,
         "the safety critic's target keeps SAC's entropy term",
         [](R r) { r.c.backup_entropy = r.flag(); }},
        {"timelimit_terminal", "0", "0/1", 0, 1, false, true, 1, nullptr,
         "truncation at the time limit is terminal; V_max then counts max_steps",
         [](R r) { r.c.timelimit_terminal = r.flag(); }},
        {"max_steps", "500", "int", 1, kSteps, false, true, 1, nullptr,
         "episode length for V_max when timelimit_terminal=1",
         [](R r) { r.c.max_steps = r.integer(); }},
        {"threads", "1", "int", 1, 64, false, false, 1, nullptr,
         "worker threads of a gradient step (the results do not depend on it)",
         [](R r) { r.c.threads = int(r.integer()); }},
        {"progress_every", "1000", "int", 1, kSteps, true, false, 1, nullptr,
         "environment steps between progress callbacks of cac_train",
         [](R r) { r.c.progress_every = r.integer(); }},
        {"publish_every", "1", "int", 1, kSteps, true, false, 1, nullptr,
         "gradient steps between publications of the weights queries read",
         [](R r) { r.c.publish_every = r.integer(); }},
    };
}

// A number in the table's own text ("0.0003", "-act_dim" is handled by its reader).
double default_number(const AgentOption &spec) {
    char *end = nullptr;
    const double v = std::strtod(spec.def, &end);
    if (end == spec.def || *end != '\0')
        fail(CAC_ERR_INTERNAL,
             std::string("options table: default of '") + spec.key + "' is not a number");
    return v;
}

}  // namespace

const std::vector<AgentOption> &agent_options() {
    static const std::vector<AgentOption> table = build_table();
    return table;
}

double OptionReader::number() const {
    return number(default_number(spec));
}

double OptionReader::number(double def) const {
    return o.get_double(spec.key, def, spec.lo, spec.hi);
}

int64_t OptionReader::integer() const {
    return o.get_int(spec.key, int64_t(default_number(spec)), int64_t(spec.lo), int64_t(spec.hi));
}

bool OptionReader::flag() const {
    return o.get_bool(spec.key, default_number(spec) != 0);
}

std::string OptionReader::text() const {
    return o.get_string(spec.key, spec.def);
}

namespace {

// "auto" gives the fallback; any other value is read alone, so that the range check and its
// message name the key.
template <class T, class Read>
bool read_or_auto(const OptionReader &r, T fallback, T *value, Read read) {
    const std::string v = r.text();
    *value = fallback;
    if (v == "auto") return true;
    Options one((std::string(r.spec.key) + "=" + v).c_str());
    *value = read(one);
    return false;
}

}  // namespace

bool OptionReader::number_or_auto(double fallback, double *value) const {
    return read_or_auto(*this, fallback, value, [&](Options &one) {
        return one.get_double(spec.key, fallback, spec.lo, spec.hi);
    });
}

bool OptionReader::integer_or_auto(int64_t fallback, int64_t *value) const {
    return read_or_auto(*this, fallback, value, [&](Options &one) {
        return one.get_int(spec.key, fallback, int64_t(spec.lo), int64_t(spec.hi));
    });
}

std::vector<int> OptionReader::int_list() const {
    std::vector<int> def;
    Options d((std::string("v=") + spec.def).c_str());
    def = d.get_int_list("v", {}, 1, 8, 1, int(spec.hi));
    return o.get_int_list(spec.key, def, 1, 8, int(spec.lo), int(spec.hi));
}

void OptionReader::bad(const std::string &value, const char *expected) const {
    fail(CAC_ERR_INVALID_ARG,
         std::string("options: key '") + spec.key + "': '" + value + "' is not " + expected);
}

std::string migrate_agent_options(const std::string &text, uint32_t version) {
    std::string extra;
    Options present(text.c_str());
    for (const AgentOption &spec : agent_options())
        if (version < spec.since && spec.before && !present.has(spec.key))
            extra += std::string(extra.empty() ? "" : ";") + spec.key + "=" + spec.before;
    return extra.empty() ? text : Options::merged(text, extra.c_str());
}

std::string agent_options_markdown() {
    std::string md =
        "# Agent options\n\n"
        "The keys of `cac_agent_create`'s options text (`key=value;key=value`), generated from\n"
        "the one table that parses them (`core/rl/agent_options.cpp`; regenerate with\n"
        "`tools/options_doc > docs/options.md`). *live*: `cac_agent_set_options` may change it\n"
        "on a live agent. *experimental*: a research knob that may change or go in a minor\n"
        "release. Unknown, repeated, malformed or out-of-range values are `CAC_ERR_INVALID_ARG`\n"
        "naming the key. Environment keys are in `include/cac/cac.h`.\n\n"
        "| key | default | type | range | live | stability | meaning |\n"
        "|---|---|---|---|---|---|---|\n";
    for (const AgentOption &s : agent_options()) {
        std::string range;
        if (s.lo != s.hi) range = format_double(s.lo) + " .. " + format_double(s.hi);
        std::string type = s.type;  // a bar would end the table cell
        for (size_t at; (at = type.find('|')) != std::string::npos;) type.replace(at, 1, ", ");
        md += std::string("| `") + s.key + "` | `" + s.def + "` | " + type + " | " + range + " | " +
              (s.live ? "yes" : "no") + " | " + (s.experimental ? "experimental" : "stable") +
              " | " + s.doc + " |\n";
    }
    return md;
}

}  // namespace cac
