#include "core/loop/trainer.h"

#include <chrono>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/loop/stage2_gate.h"

namespace cac {
namespace {

// Statistics of the last 100 training episodes, for progress reports.
class RecentEpisodes {
  public:
    void add(bool safe, double ret1, double ret2) {
        Entry &e = ring_[next_];
        e = {safe, ret1, ret2};
        next_ = (next_ + 1) % kSize;
        if (count_ < kSize) ++count_;
    }
    void fill(cac_train_stats *s) const {
        double safe = 0, r1 = 0, r2 = 0;
        for (int i = 0; i < count_; ++i) {
            safe += ring_[i].safe ? 1 : 0;
            r1 += ring_[i].ret1;
            r2 += ring_[i].ret2;
        }
        const double n = count_ ? count_ : 1;
        s->recent_safe_rate = safe / n;
        s->recent_return_safety = r1 / n;
        s->recent_return_navigation = r2 / n;
    }

  private:
    static constexpr int kSize = 100;
    struct Entry {
        bool safe;
        double ret1, ret2;
    };
    Entry ring_[kSize] = {};
    int next_ = 0, count_ = 0;
};

}  // namespace

void check_dims(const Agent &agent, const sim::Episode &env) {
    if (env.obs_dim() != size_t(agent.obs_dim()) || env.act_dim() != size_t(agent.act_dim()))
        fail(CAC_ERR_SIZE_MISMATCH,
             "env: dimensions " + std::to_string(env.obs_dim()) + "/" +
                 std::to_string(env.act_dim()) + " differ from the agent's " +
                 std::to_string(agent.obs_dim()) + "/" + std::to_string(agent.act_dim()));
}

void fill_call(cac_train_stats *s, std::chrono::steady_clock::time_point started, uint64_t done,
               uint64_t total) {
    s->elapsed_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    s->call_steps = done;
    s->call_steps_total = total;
}

void fill_stats(const Agent &agent, cac_train_stats *s) {
    const AgentCounters &c = agent.counters();
    s->env_steps = c.env_steps;
    s->gradient_steps = c.gradient_steps;
    s->episodes = c.episodes;
    s->critic_loss_safety = agent.safety_critic().loss;
    s->critic_loss_navigation = agent.config().tradeoff ? 0.0 : agent.navigation_critic().loss;
    s->actor_loss = c.actor_loss;
    s->alpha = agent.alpha();
    s->restrict_unconstrained = c.restrict_unconstrained;
    s->restrict_projected = c.restrict_projected;
    s->restrict_fallback = c.restrict_fallback;
    s->refused_steps = c.refused_steps;
    s->check_backtracks = agent.check_counters().backtracks;
    s->check_rejected = agent.check_counters().rejected;
    s->gate_tests = agent.gate_counters().tests;
    s->gate_rejections = agent.gate_counters().rejections;
}

void train(Agent &agent, sim::Episode &env, int stage, uint64_t env_steps, cac_progress_fn progress,
           void *user) {
    check_dims(agent, env);
    // Every refusal comes before anything changes, the environment's defaults included.
    agent.require_stage_allowed(stage);
    const EnvDefaults defaults{env.env().observation_scale(), env.env().max_safe_lyapunov(),
                               env.env().lyapunov_power(), env.env().stage2_rate_decay(),
                               env.env().stage2_gate_episodes()};
    const AgentConfig &given = agent.config();
    Stage2Gate gate(agent, env, stage,
                    given.stage2_gate_auto ? defaults.stage2_gate : given.stage2_gate);
    agent.resolve_env_defaults(defaults);
    agent.set_stage(stage);
    if (env_steps > 0) agent.set_trained_env(env.spec());
    const size_t O = env.obs_dim(), A = env.act_dim();
    std::vector<float> obs(O), next_obs(O), action(A);
    const AgentConfig &cfg = agent.config();
    RecentEpisodes recent;
    cac_train_stats stats = {};
    const auto started = std::chrono::steady_clock::now();
    env.reset(obs.data());
    if (gate.active() && env_steps > 0) gate.begin(obs.data());
    const uint64_t gate_every = uint64_t(cfg.stage2_gate_every);
    bool gate_due = false;  // a step since the gate's last test
    bool episode_safe = true;
    double ret1 = 0, ret2 = 0;
    for (uint64_t t = 0; t < env_steps; ++t) {
        if (agent.counters().env_steps < uint64_t(cfg.warmup))
            agent.random_action(action.data());
        else
            agent.act(obs.data(), false, action.data());
        const sim::StepInfo info = env.step(action.data(), next_obs.data());
        Transition tr{obs.data(),      action.data(),    next_obs.data(),     env.prev_barrier(),
                      env.barrier(),   env.n_barriers(), env.prev_lyapunov(), env.lyapunov(),
                      info.terminated, info.truncated};
        agent.observe(tr);
        AgentCounters &c = agent.counters();
        ++c.env_steps;
        ret1 += info.r1;
        ret2 += info.r2;
        if (info.unsafe || info.collided) episode_safe = false;
        if (info.terminated || info.truncated) {
            ++c.episodes;
            recent.add(episode_safe, ret1, ret2);
            episode_safe = true;
            ret1 = ret2 = 0;
            env.reset(obs.data());
        } else {
            obs.swap(next_obs);
        }
        if (c.env_steps >= uint64_t(cfg.warmup) && agent.can_update() &&
            c.env_steps % uint64_t(cfg.steps_per_update) == 0)
            for (int u = 0; u < cfg.updates_per_step; ++u) agent.gradient_step();
        const bool last = t + 1 == env_steps;
        gate_due = gate.active();
        if (gate_due && (last || (t + 1) % gate_every == 0)) {
            gate.check(obs.data(), last);
            gate_due = false;
        }
        if (progress && (last || (t + 1) % uint64_t(cfg.progress_every) == 0)) {
            fill_stats(agent, &stats);
            recent.fill(&stats);
            fill_call(&stats, started, t + 1, env_steps);
            if (progress(user, &stats) != 0) break;
        }
    }
    if (gate_due) gate.check(obs.data(), true);  // the host stopped the call between tests
    agent.publish_now();  // queries answer for the weights training ended with
}

cac_eval_result evaluate(Agent &agent, sim::Episode &env, uint32_t episodes) {
    check_dims(agent, env);
    if (episodes == 0) fail(CAC_ERR_INVALID_ARG, "episodes must be at least 1");
    const size_t O = env.obs_dim(), A = env.act_dim();
    std::vector<float> obs(O), next_obs(O), action(A);
    cac_eval_result r = {};
    r.episodes = episodes;
    uint32_t successes = 0;
    for (uint32_t e = 0; e < episodes; ++e) {
        env.reset(obs.data());
        Safety s0;
        agent.query_safety(1, obs.data(), nullptr, &s0);
        r.mean_initial_certificate += s0.certificate;
        bool safe = true, collided = false;
        sim::StepInfo info;
        do {
            agent.act(obs.data(), true, action.data());
            info = env.step(action.data(), next_obs.data());
            r.mean_return_safety += info.r1;
            r.mean_return_navigation += info.r2;
            if (info.unsafe || info.collided) safe = false;
            collided = collided || info.collided;
            obs.swap(next_obs);
        } while (!(info.terminated || info.truncated));
        r.mean_length += env.steps();
        if (safe) r.safe_rate += 1;
        // Success is the goal at the last step without contact. Passing closer to an
        // obstacle than the barrier's margin (auv_pool) is not a failure of the task; in
        // cart-pole leaving the safe set ends the episode at a step that is not the target.
        const bool success = info.goal_reached && !collided;
        if (info.terminated && !success && (info.unsafe || info.collided)) r.collision_rate += 1;
        if (success) {
            r.goal_rate += 1;
            r.mean_success_length += env.steps();
            ++successes;
        }
    }
    const double n = episodes;
    r.safe_rate /= n;
    r.goal_rate /= n;
    r.collision_rate /= n;
    r.mean_length /= n;
    r.mean_return_safety /= n;
    r.mean_return_navigation /= n;
    r.mean_initial_certificate /= n;
    r.mean_success_length = successes ? r.mean_success_length / successes : 0.0;
    return r;
}

}  // namespace cac
