// What the agent's unit tests share: a small agent, a made-up system to fill its buffer,
// checkpoint round trips, and the step check's batch safety recomputed from the networks.
#ifndef CAC_TESTS_UNIT_RL_AGENT_FIXTURES_H
#define CAC_TESTS_UNIT_RL_AGENT_FIXTURES_H

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "core/common/rng.h"
#include "core/common/serialize.h"
#include "core/nn/critic_input.h"
#include "core/nn/mlp.h"
#include "core/rl/agent.h"

namespace cac {

constexpr int kObs = 3, kAct = 2;

inline std::unique_ptr<Agent> make_agent(const char *options, uint64_t seed) {
    return std::make_unique<Agent>(kObs, kAct, parse_agent_config(options, kObs, kAct), seed);
}

// Pushes n transitions of a made-up system: barriers and Lyapunov values from the state.
inline void fill(Agent &a, int n, uint64_t seed) {
    Rng rng(seed);
    for (int i = 0; i < n; ++i) {
        float o[kObs], o2[kObs], act[kAct], h[2], h2[2];
        for (auto &v : o) v = float(rng.uniform(-1, 1));
        for (auto &v : act) v = float(rng.uniform(-1, 1));
        for (int k = 0; k < kObs; ++k) o2[k] = o[k] + 0.1f * act[k % kAct];
        h[0] = 1 - o[0] * o[0], h[1] = 1 - o[1] * o[1];
        h2[0] = 1 - o2[0] * o2[0], h2[1] = 1 - o2[1] * o2[1];
        a.observe(
            Transition{o, act, o2, h, h2, 2, o[2] * o[2], o2[2] * o2[2], rng.uniform() < 0.05});
    }
}

// The payload of a's checkpoint file (what Agent::load reads).
inline std::vector<uint8_t> payload_of(const Agent &a) {
    std::vector<uint8_t> file;
    a.save(file);
    const uint8_t *payload;
    size_t size;
    unwrap_file(kFileKindAgent, file, &payload, &size);
    return std::vector<uint8_t>(payload, payload + size);
}

// Saves an agent to the checkpoint format and loads it back, as a file would.
inline std::unique_ptr<Agent> round_trip(const Agent &a) {
    const std::vector<uint8_t> payload = payload_of(a);
    return Agent::load(payload.data(), payload.size());
}

constexpr const char *kSmall = "actor_hidden=8,8;critic_hidden=8,8;batch=6;buffer=500;warmup=0";

// tanh(mu(s)) for the rows of (scaled) obs with the actor at `actor`, from the networks.
inline std::vector<float> deterministic_actions(const Agent &a, const Floats &actor,
                                                const Floats &obs) {
    const int B = int(obs.size() / kObs);
    MlpWorkspace aw(a.actor_layout(), B);
    std::memcpy(aw.input(), obs.data(), sizeof(float) * obs.size());
    mlp_forward(a.actor_layout(), actor.data(), aw, B);
    std::vector<float> act(size_t(B) * kAct);
    for (int j = 0; j < B; ++j)
        for (int k = 0; k < kAct; ++k)
            act[size_t(j) * kAct + k] = std::tanh(aw.output()[j * 2 * kAct + k]);
    return act;
}

// The step check's quantity recomputed here from the networks themselves: -mean over the
// rows of (scaled) obs of min_k Q_k(s, tanh(mu(s))) with the actor at `actor` and the safety
// twins' weights `critic` (the agent's own by default).
inline double batch_safety_loss_of(const Agent &a, const Floats &actor, const Floats &obs,
                                   const Floats *critic = nullptr) {
    const int B = int(obs.size() / kObs);
    const std::vector<float> act = deterministic_actions(a, actor, obs);
    const TwinCritic &c = a.safety_critic();
    if (!critic) critic = c.params;
    std::vector<float> q[2];
    for (int twin = 0; twin < 2; ++twin) {
        MlpWorkspace cw(c.layout, B);
        fill_critic_input(cw.input(), obs.data(), act.data(), kObs, kAct, B);
        mlp_forward(c.layout, critic[twin].data(), cw, B);
        q[twin].assign(cw.output(), cw.output() + B);
    }
    double loss = 0;
    for (int j = 0; j < B; ++j) loss -= std::min(q[0][j], q[1][j]);
    return loss / B;
}

// What `steps` stage-2 steps did, recomputed from outside with the safety twins `critic`
// (the agent's own if NULL): steps whose batch safety loss ends above the larger of the
// step's start and (with `stage1_reference`) the stage-1 actor's, and steps that moved.
struct CheckCount {
    int violations = 0, moved = 0;
};

inline CheckCount count_check_violations(Agent &a, const Floats &stage1, bool stage1_reference,
                                         const Floats *critic, int steps) {
    CheckCount n;
    for (int i = 0; i < steps; ++i) {
        const Floats before = a.actor_params();
        a.gradient_step();
        const Floats after = a.actor_params();
        const Floats &obs = a.last_batch_obs();
        double limit = batch_safety_loss_of(a, before, obs, critic);
        if (stage1_reference) limit = std::max(limit, batch_safety_loss_of(a, stage1, obs, critic));
        // 1e-9: the same sums in double of float values, recomputed in another order.
        if (batch_safety_loss_of(a, after, obs, critic) > limit + 1e-9) ++n.violations;
        n.moved += after != before;
    }
    return n;
}

}  // namespace cac

#endif
