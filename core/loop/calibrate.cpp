#include "core/loop/calibrate.h"

#include <string>

#include "core/common/error.h"
#include "core/loop/calibration_stats.h"
#include "core/loop/trainer.h"

namespace cac {
namespace {

// Steps pi_det from the env's current state until it leaves the safe set (true), ends safely
// or `steps` pass (false). The clock restarts before every step: the horizon is the call's.
bool fails_within(Agent &agent, sim::Episode &env, float *obs, float *next, float *action,
                  uint32_t steps) {
    const size_t O = env.obs_dim();
    for (uint32_t t = 0; t < steps; ++t) {
        agent.deterministic_action(obs, action);
        env.restart_clock();
        const sim::StepInfo info = env.step(action, next);
        if (info.unsafe || info.collided) return true;
        if (info.terminated) return false;
        std::copy(next, next + O, obs);
    }
    return false;
}

}  // namespace

Outcomes draw_outcomes(Agent &agent, sim::Episode &env, uint32_t states, uint32_t horizon) {
    check_dims(agent, env);
    const size_t O = env.obs_dim(), A = env.act_dim();
    Outcomes out;
    out.obs.resize(size_t(states) * O);
    out.unsafe.resize(states);
    std::vector<float> obs(O), next(O), action(A);
    for (uint32_t i = 0; i < states; ++i) {
        env.reset(obs.data());
        bool known = false, unsafe = false;
        if (i % 2 == 1) {
            // A visited state: walk to a uniform step; a termination on the way fixes the
            // outcome of the state before it.
            const uint64_t walk = 1 + agent.below(horizon);
            for (uint64_t t = 0; t < walk && !known; ++t) {
                agent.deterministic_action(obs.data(), action.data());
                env.restart_clock();
                const sim::StepInfo info = env.step(action.data(), next.data());
                if (info.unsafe || info.collided || info.terminated) {
                    known = true;
                    unsafe = info.unsafe || info.collided;
                } else {
                    obs.swap(next);
                }
            }
        }
        std::copy(obs.begin(), obs.end(), &out.obs[size_t(i) * O]);
        if (!known)
            unsafe = fails_within(agent, env, obs.data(), next.data(), action.data(), horizon);
        out.unsafe[i] = unsafe ? 1 : 0;
    }
    return out;
}

Calibration calibrate(Agent &agent, sim::Episode &env, uint32_t states, uint32_t horizon,
                      double confidence) {
    if (states < 100 || states > CAC_MAX_CALIBRATION_STATES)
        fail(CAC_ERR_INVALID_ARG,
             "states: " + std::to_string(states) + " is not in [100, 1000000]");
    if (horizon == 0) fail(CAC_ERR_INVALID_ARG, "horizon must be at least 1");
    if (!(confidence > 0.0 && confidence < 1.0))
        fail(CAC_ERR_INVALID_ARG,
             "confidence: " + std::to_string(confidence) + " is not in (0, 1)");
    const Outcomes o = draw_outcomes(agent, env, states, horizon);
    std::vector<Safety> answers(states);
    agent.query_safety(states, o.obs.data(), nullptr, answers.data());
    std::vector<float> cert(states);
    Calibration c;
    for (uint32_t i = 0; i < states; ++i) {
        cert[i] = answers[i].certificate;
        c.unsafe += o.unsafe[i];
    }
    const double epsilon = agent.config().epsilon;
    // Never below 1 - epsilon, the certificate's own meaning (docs/safety-runtime.md: at most
    // epsilon of V_max lost, no failure within about log(epsilon) / log(gamma) steps): a
    // threshold the calibration states allow lower still admits states whose certificate says
    // failure comes sooner, and a shield that keeps the system on that edge finds them.
    const ThresholdChoice t = choose_threshold(cert, o.unsafe, epsilon, confidence, 1.0 - epsilon);
    c.present = true;
    c.states = states;
    c.horizon = horizon;
    c.confidence = confidence;
    c.epsilon = epsilon;
    c.threshold = t.threshold;
    c.certified = uint32_t(t.certified);
    c.certified_unsafe = uint32_t(t.certified_bad);
    c.risk_bound = t.risk_bound;
    c.auroc = auroc_good(cert, o.unsafe);
    agent.set_calibration(c);
    return c;
}

}  // namespace cac
