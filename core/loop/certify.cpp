#include "core/loop/certify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/common/options.h"
#include "core/loop/trainer.h"
#include "core/nn/adam.h"

namespace cac {
namespace {

// The certification samples: (s, a) with the discounted r1 return of taking a in s and then
// following pi_det, cut after `horizon` steps; the rest of the return is disc * V(boot)
// (disc 0 when the rollout ended first).
struct Samples {
    std::vector<float> obs, act, boot, ret, disc;
    size_t size() const { return ret.size(); }
    void add(const float *o, const float *a, const float *b, double r, double d, size_t O,
             size_t A) {
        obs.insert(obs.end(), o, o + O);
        act.insert(act.end(), a, a + A);
        boot.insert(boot.end(), b, b + O);
        ret.push_back(float(r));
        disc.push_back(float(d));
    }
};

// One rollout of pi_det from the env's current state: up to `steps` steps, with r1 of each
// and the observations visited (obs[0] the start). The clock restarts before every step, so
// the environment's time limit never cuts it: the horizon is certification's own.
struct Rollout {
    std::vector<float> obs, r1;
    size_t steps = 0;
    bool ended = false;       // terminated before `steps`
    bool ended_safe = false;  // ... in a safe state (a goal): safe from there on
};

class Certifier {
  public:
    Certifier(Agent &agent, sim::Episode &env, const CertifyOptions &opt)
        : agent_(agent), env_(env), opt_(opt), O_(env.obs_dim()), A_(env.act_dim()) {
        const double gamma = agent.config().gamma;
        horizon_ = opt.horizon;
        gamma_h_ = std::pow(gamma, horizon_);
        v_max_ = agent.config().v_max();
        can_branch_ = env.state_size() > 0 && opt.branch > 0.0;
        if (can_branch_) state_.resize(env.state_size());
        const size_t longest = size_t(opt.starts) + size_t(horizon_);
        main_.obs.resize((longest + 1) * O_);
        main_.r1.resize(longest);
        branch_.obs.resize((size_t(horizon_) + size_t(opt.branch_keeps) + 1) * O_);
        branch_.r1.resize(size_t(horizon_) + size_t(opt.branch_keeps));
        action_.resize(A_);
        scratch_obs_.resize(O_);
    }

    // One reset and its rollout; returns the environment steps it took.
    uint64_t collect_one() {
        uint64_t used = 0;
        env_.reset(main_.obs.data());
        roll(main_, size_t(opt_.starts) + size_t(horizon_), nullptr, &used);
        const size_t kept = std::min(size_t(opt_.starts), main_.steps);
        for (size_t i = 0; i < kept; ++i) {
            agent_.deterministic_action(&main_.obs[i * O_], action_.data());
            add_return(main_, i, action_.data());
        }
        ++rollouts_;
        return used;
    }

    uint64_t rollouts() const { return rollouts_; }
    const Samples &data() const { return data_; }

  private:
    // Rolls pi_det `steps` steps into r (r.obs[0] must hold the current observation). A
    // branch may start at any of the first opt_.starts states (only for the main rollout:
    // `first` NULL).
    void roll(Rollout &r, size_t steps, const float *first, uint64_t *used) {
        r.steps = 0;
        r.ended = r.ended_safe = false;
        for (size_t t = 0; t < steps; ++t) {
            const float *o = &r.obs[t * O_];
            if (!first && t < size_t(opt_.starts) && can_branch_ &&
                agent_.uniform01() < opt_.branch)
                *used += run_branch(o);
            if (first && t == 0)
                std::copy(first, first + A_, action_.begin());
            else
                agent_.deterministic_action(o, action_.data());
            env_.restart_clock();
            const sim::StepInfo info = env_.step(action_.data(), &r.obs[(t + 1) * O_]);
            ++*used;
            r.r1[t] =
                agent_.safety_reward_of(env_.prev_barrier(), env_.barrier(), env_.n_barriers());
            r.steps = t + 1;
            if (info.terminated) {
                r.ended = true;
                r.ended_safe = !(info.unsafe || info.collided);
                break;
            }
        }
    }

    // From state i of r, the return of following r from there and where it bootstraps.
    void add_return(const Rollout &r, size_t i, const float *action) {
        const double gamma = agent_.config().gamma;
        const size_t end = std::min(r.steps, i + size_t(horizon_));
        double g = 0.0, w = 1.0;
        for (size_t k = i; k < end; ++k) {
            g += w * r.r1[k];
            w *= gamma;
        }
        double disc = 0.0;
        if (end == i + size_t(horizon_) && !(r.ended && end == r.steps)) {
            disc = gamma_h_;
        } else if (r.ended_safe) {
            g += w * v_max_;  // a safe ending (a goal) stays safe: r1 = 1 from there on
        }
        const float *boot = &r.obs[end * O_];
        data_.add(&r.obs[i * O_], action, boot, g, disc, O_, A_);
    }

    // A branch at the current state: a uniform random action held for 1..opt_.push steps
    // (so the state leaves where the policy would take it: fast carts, vehicles turned at
    // walls), then pi_det. It adds Q1(s, a) at the push's last state and V1 at the next
    // opt_.branch_keeps states under pi_det; the env is put back where it was. Returns the
    // steps it took.
    uint64_t run_branch(const float *obs) {
        env_.get_state(state_.data());
        std::vector<float> &a = scratch_act_;
        a.resize(A_);
        agent_.random_action(a.data());
        std::copy(obs, obs + O_, branch_.obs.begin());
        uint64_t used = 0;
        const uint64_t hold = agent_.below(uint64_t(opt_.push));  // steps before the last
        bool ended = false;
        for (uint64_t j = 0; j < hold && !ended; ++j) {
            env_.restart_clock();
            const sim::StepInfo info = env_.step(a.data(), scratch_obs_.data());
            ++used;
            if (info.terminated) {
                // The push itself ended the episode: Q1 of its last state and action is
                // that step's r1 alone (and a safe ending's tail).
                const double r =
                    agent_.safety_reward_of(env_.prev_barrier(), env_.barrier(), env_.n_barriers());
                const bool safe = !(info.unsafe || info.collided);
                data_.add(branch_.obs.data(), a.data(), scratch_obs_.data(),
                          r + (safe ? agent_.config().gamma * v_max_ : 0.0), 0.0, O_, A_);
                ended = true;
            } else {
                std::copy(scratch_obs_.begin(), scratch_obs_.end(), branch_.obs.begin());
            }
        }
        if (!ended) {
            roll(branch_, size_t(horizon_) + size_t(opt_.branch_keeps), a.data(), &used);
            add_return(branch_, 0, a.data());
            for (size_t i = 1; i <= size_t(opt_.branch_keeps) && i < branch_.steps; ++i) {
                agent_.deterministic_action(&branch_.obs[i * O_], action_.data());
                add_return(branch_, i, action_.data());
            }
        }
        env_.set_state(state_.data(), state_.size(), scratch_obs_.data());
        return used;
    }

    Agent &agent_;
    sim::Episode &env_;
    CertifyOptions opt_;
    size_t O_, A_;
    int horizon_ = 0;
    double gamma_h_ = 0, v_max_ = 0;
    bool can_branch_ = false;
    std::vector<double> state_;
    Rollout main_, branch_;
    std::vector<float> action_, scratch_obs_, scratch_act_;
    Samples data_;
    uint64_t rollouts_ = 0;
};

}  // namespace

CertifyOptions parse_certify_options(const char *text, double gamma) {
    Options o(text, "certify options");
    CertifyOptions c;
    c.horizon = int(o.get_int("horizon", 0, 0, 100000));
    if (c.horizon == 0) c.horizon = int(std::ceil(std::log(0.01) / std::log(gamma)));
    c.starts = int(o.get_int("starts", c.starts, 1, 100000));
    c.branch = o.get_double("branch", c.branch, 0.0, 1.0);
    c.push = int(o.get_int("push", c.push, 1, 100000));
    c.branch_keeps = int(o.get_int("branch_keeps", c.branch_keeps, 0, 100000));
    c.gradient_steps = o.get_int("gradient_steps", 0, 0, int64_t(1) << 40);
    c.lr = o.get_positive("lr", c.lr, 1.0);
    o.finish();
    return c;
}

void certify(Agent &agent, sim::Episode &env, uint64_t env_steps, const CertifyOptions &opt,
             cac_progress_fn progress, void *user) {
    agent.require_trainable("cac_certify");
    check_dims(agent, env);
    const AgentConfig &cfg = agent.config();
    if (cfg.tradeoff)
        fail(CAC_ERR_BAD_STATE,
             "agent: a trade-off agent (reward=tradeoff:X) has no safety "
             "critic to certify");
    if (cfg.timelimit_terminal)
        fail(CAC_ERR_BAD_STATE,
             "agent: certification evaluates the infinite-horizon return; "
             "an agent with timelimit_terminal=1 has a finite-horizon one");
    if (env_steps == 0) fail(CAC_ERR_INVALID_ARG, "env_steps must be at least 1");

    cac_train_stats stats = {};
    const auto started = std::chrono::steady_clock::now();
    // call_steps / call_steps_total count the current phase: rollout steps, then fit steps,
    // so a callback's rate and ETA hold in both.
    const auto report = [&](uint64_t steps, uint64_t rollouts, uint64_t grads, double loss,
                            uint64_t done, uint64_t total) {
        if (!progress) return false;
        fill_stats(agent, &stats);
        fill_call(&stats, started, std::min(done, total), total);
        stats.env_steps = steps;
        stats.episodes = rollouts;
        stats.gradient_steps = grads;
        stats.critic_loss_safety = loss;
        return progress(user, &stats) != 0;
    };

    Certifier collector(agent, env, opt);
    uint64_t used = 0, next_report = 10000;
    bool stop = false;
    while (used < env_steps && !stop) {
        used += collector.collect_one();
        if (used >= next_report) {
            next_report = used + 10000;
            stop = report(used, collector.rollouts(), 0, 0.0, used, env_steps);
        }
    }
    if (stop) return;
    const Samples &d = collector.data();
    const size_t N = d.size(), B = size_t(cfg.batch), O = env.obs_dim(), A = env.act_dim();
    if (N < B)
        fail(CAC_ERR_INVALID_ARG, "env_steps: " + std::to_string(env_steps) + " steps gave " +
                                      std::to_string(N) +
                                      " samples, fewer than batch=" + std::to_string(B));
    // From here the critic is fit to this environment: a stopped or refused call is not.
    agent.set_trained_env(env.spec());
    const int64_t steps =
        opt.gradient_steps > 0 ? opt.gradient_steps : std::max<int64_t>(30000, int64_t(8 * N / B));

    // Fresh moments: the critic's training optimizer tracked other targets.
    const size_t P = agent.safety_critic().params[0].size();
    Adam adam[2] = {Adam(P, AdamConfig{opt.lr}), Adam(P, AdamConfig{opt.lr})};
    std::vector<float> obs(B * O), act(B * A), boot(B * O), y(B), vboot(B);
    std::vector<size_t> idx(B);
    double loss_sum = 0;
    int64_t loss_n = 0;
    for (int64_t s = 0; s < steps; ++s) {
        for (size_t j = 0; j < B; ++j) {
            const size_t i = size_t(agent.below(N));
            idx[j] = i;
            std::copy(&d.obs[i * O], &d.obs[i * O] + O, &obs[j * O]);
            std::copy(&d.act[i * A], &d.act[i * A] + A, &act[j * A]);
            std::copy(&d.boot[i * O], &d.boot[i * O] + O, &boot[j * O]);
        }
        agent.policy_values(B, boot.data(), vboot.data());
        for (size_t j = 0; j < B; ++j) y[j] = d.ret[idx[j]] + d.disc[idx[j]] * vboot[j];
        // The rate falls linearly to 0: a constant one leaves the fit at its noise floor,
        // and certificates are read against thresholds near 1.
        const double lr = opt.lr * (1.0 - double(s) / double(steps));
        loss_sum += agent.fit_safety_critic(obs.data(), act.data(), y.data(), adam, float(lr));
        ++loss_n;
        if ((s + 1) % 1000 == 0 || s + 1 == steps) {
            stop = report(used, collector.rollouts(), uint64_t(s + 1), loss_sum / double(loss_n),
                          uint64_t(s + 1), uint64_t(steps));
            loss_sum = 0;
            loss_n = 0;
            if (stop) break;
        }
    }
    agent.finish_safety_fit();
}

}  // namespace cac
