#include "sim/custom_env.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/common/error.h"

namespace cac {
namespace sim {
namespace {

class CustomEnv : public Env {
  public:
    CustomEnv(const cac_env_callbacks &cb, void *user) : cb_(cb), user_(user) {}
    ~CustomEnv() override {
        if (cb_.destroy) cb_.destroy(user_);
    }
    size_t obs_dim() const override { return cb_.obs_dim; }
    size_t act_dim() const override { return cb_.act_dim; }
    size_t n_barriers() const override { return cb_.n_barriers; }
    uint32_t max_episode_steps() const override { return cb_.max_episode_steps; }

    void reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) override {
        const int rc = cb_.reset(user_, seed, obs, barrier, lyapunov);
        if (rc != 0) fail(CAC_ERR_INTERNAL, "callbacks->reset returned " + std::to_string(rc));
    }

    StepOutcome step(const float *action, float *next_obs, float *barrier,
                     float *lyapunov) override {
        int terminated = 0, goal = 0;
        const int rc = cb_.step(user_, action, next_obs, barrier, lyapunov, &terminated, &goal);
        if (rc != 0) fail(CAC_ERR_INTERNAL, "callbacks->step returned " + std::to_string(rc));
        StepOutcome o;
        o.terminated = terminated != 0;
        o.goal_reached = goal != 0;
        return o;
    }

    // Without state callbacks the size is 0 and Env's defaults refuse get and set.
    size_t state_size() const override { return state_cb_.state_size; }

    void get_state(double *state) const override {
        if (!state_cb_.get_state) return Env::get_state(state);
        // Into a copy first, so that a failing callback leaves the caller's buffer alone.
        const int rc = state_cb_.get_state(user_, scratch_.data());
        if (rc != 0)
            fail(CAC_ERR_INTERNAL, "state_callbacks->get_state returned " + std::to_string(rc));
        for (size_t i = 0; i < scratch_.size(); ++i)
            if (!std::isfinite(scratch_[i]))
                fail(CAC_ERR_INTERNAL,
                     "state_callbacks->get_state wrote a NaN or infinite "
                     "state[" +
                         std::to_string(i) + "]");
        std::copy(scratch_.begin(), scratch_.end(), state);
    }

    void set_state(const double *state, float *obs, float *barrier, float *lyapunov) override {
        if (!state_cb_.set_state) return Env::set_state(state, obs, barrier, lyapunov);
        if (state_cb_.set_state(user_, state, obs, barrier, lyapunov) != 0)
            fail(CAC_ERR_INVALID_ARG, "state: the host's set_state callback rejected the state");
    }

    void install_state_callbacks(const cac_env_state_callbacks &cb) {
        if (!cb.get_state) fail(CAC_ERR_NULL_ARG, "callbacks->get_state is NULL");
        if (!cb.set_state) fail(CAC_ERR_NULL_ARG, "callbacks->set_state is NULL");
        if (cb.state_size == 0 || cb.state_size > CAC_MAX_ENV_STATE)
            fail(CAC_ERR_INVALID_ARG, "callbacks->state_size: " + std::to_string(cb.state_size) +
                                          " is not in [1, " + std::to_string(CAC_MAX_ENV_STATE) +
                                          "]");
        scratch_.assign(cb.state_size, 0.0);
        state_cb_ = cb;
    }

    std::string describe() const override {
        return "{\"env\":\"custom\",\"obs_dim\":" + std::to_string(cb_.obs_dim) +
               ",\"act_dim\":" + std::to_string(cb_.act_dim) +
               ",\"n_barriers\":" + std::to_string(cb_.n_barriers) +
               ",\"max_episode_steps\":" + std::to_string(cb_.max_episode_steps) + "}";
    }

  private:
    cac_env_callbacks cb_;
    void *user_;
    cac_env_state_callbacks state_cb_{};   // all zero until installed
    mutable std::vector<double> scratch_;  // get_state's copy, sized once at installation
};

}  // namespace

void set_state_callbacks(Env &env, const cac_env_state_callbacks &callbacks) {
    auto *custom = dynamic_cast<CustomEnv *>(&env);
    if (!custom)
        fail(CAC_ERR_BAD_STATE,
             "env: state callbacks are for host environments (cac_env_create_custom); a "
             "built-in environment has its own state");
    custom->install_state_callbacks(callbacks);
}

std::unique_ptr<Env> make_custom_env(const cac_env_callbacks &cb, void *user) {
    if (!cb.reset) fail(CAC_ERR_NULL_ARG, "callbacks->reset is NULL");
    if (!cb.step) fail(CAC_ERR_NULL_ARG, "callbacks->step is NULL");
    if (cb.obs_dim == 0 || cb.obs_dim > 4000)
        fail(CAC_ERR_INVALID_ARG,
             "callbacks->obs_dim: " + std::to_string(cb.obs_dim) + " is not in [1, 4000]");
    if (cb.act_dim == 0 || cb.act_dim > 64)
        fail(CAC_ERR_INVALID_ARG,
             "callbacks->act_dim: " + std::to_string(cb.act_dim) + " is not in [1, 64]");
    if (cb.n_barriers == 0 || cb.n_barriers > 1024)
        fail(CAC_ERR_INVALID_ARG,
             "callbacks->n_barriers: " + std::to_string(cb.n_barriers) + " is not in [1, 1024]");
    if (cb.max_episode_steps == 0)
        fail(CAC_ERR_INVALID_ARG, "callbacks->max_episode_steps must be at least 1");
    return std::make_unique<CustomEnv>(cb, user);
}

}  // namespace sim
}  // namespace cac
