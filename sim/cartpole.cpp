#include "sim/cartpole.h"

#include <algorithm>
#include <cmath>

#include "core/common/error.h"
#include "core/common/rng.h"
#include "sim/json.h"

namespace cac {
namespace sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

CartPoleParams cartpole_params(Options &options) {
    CartPoleParams p;
    p.max_steps = uint32_t(options.get_int("max_steps", 500, 1, 1000000000));
    p.force_mag = options.get_positive("force_mag", 10.0, 1e6);
    p.gravity = options.get_double("gravity", 9.8, 0.0, 1e4);
    p.masscart = options.get_positive("masscart", 1.0, 1e6);
    p.masspole = options.get_positive("masspole", 0.1, 1e6);
    p.length = options.get_positive("length", 0.5, 1e4);
    p.tau = options.get_positive("tau", 0.02, 1.0);
    p.x_threshold = options.get_positive("x_threshold", 2.4, 1e6);
    // Beyond 90 degrees the pole hangs below the cart; the barrier h2 would call that safe.
    p.theta_threshold_deg = options.get_positive("theta_threshold_deg", 12.0, 90.0);
    p.reset_scale = options.get_positive("reset_scale", 0.8, 1.0);
    p.reset_velocity = options.get_double("reset_velocity", 0.05, 0.0, 1e3);
    // A target outside the safe range would make the navigation task contradict the barrier.
    p.target_x = options.get_double("target_x", 2.0, -p.x_threshold, p.x_threshold);
    p.target_tolerance = options.get_positive("target_tolerance", 0.2, 1e6);
    return p;
}

std::unique_ptr<Env> make_cartpole(Options &options) {
    return std::make_unique<CartPole>(cartpole_params(options));
}

// Gymnasium's conversion, 12 * 2 * pi / 360, in its order so the bound is the same double.
CartPole::CartPole(const CartPoleParams &params)
    : params_(params), theta_threshold_(params.theta_threshold_deg * 2 * kPi / 360) {}

void CartPole::set_state(const double s[4]) {
    std::copy(s, s + 4, s_);
}

void CartPole::get_state(double *state) const {
    std::copy(s_, s_ + 4, state);
}

std::vector<double> CartPole::observation_scale() const {
    return {1.0, 1.0, params_.x_threshold / theta_threshold_, 1.0};
}

double CartPole::max_safe_lyapunov() const {
    const double far = params_.x_threshold + std::fabs(params_.target_x);
    return far * far;
}

void CartPole::set_state(const double *state, float *obs, float *barrier, float *lyapunov) {
    const char *names[4] = {"x", "v", "theta", "omega"};
    for (int i = 0; i < 4; ++i) require_float_range(state[i], names[i]);
    require_within(state[0], params_.x_threshold, "x", "x_threshold");
    require_within(state[2], theta_threshold_, "theta", "the theta threshold");
    set_state(state);
    observe(obs, barrier, lyapunov);
}

void CartPole::observe(float *obs, float *barrier, float *lyapunov) const {
    for (int i = 0; i < 4; ++i) obs[i] = float(s_[i]);
    const double xt2 = params_.x_threshold * params_.x_threshold;
    const double tt2 = theta_threshold_ * theta_threshold_;
    barrier[0] = float((xt2 - s_[0] * s_[0]) / xt2);
    barrier[1] = float((tt2 - s_[2] * s_[2]) / tt2);
    const double dx = s_[0] - params_.target_x;
    *lyapunov = float(dx * dx);
}

void CartPole::reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    // One generator per reset, seeded by the episode seed alone: an episode is reproducible
    // from its seed whatever ran before. Draw order is the state order x, v, theta, omega.
    Rng rng(seed);
    const double xr = params_.reset_scale * params_.x_threshold;
    const double tr = params_.reset_scale * theta_threshold_;
    const double vr = params_.reset_velocity;
    s_[0] = rng.uniform(-xr, xr);
    s_[1] = rng.uniform(-vr, vr);
    s_[2] = rng.uniform(-tr, tr);
    s_[3] = rng.uniform(-vr, vr);
    observe(obs, barrier, lyapunov);
}

StepOutcome CartPole::step(const float *action, float *next_obs, float *barrier, float *lyapunov) {
    // Gymnasium's CartPoleEnv.step with kinematics_integrator = "euler", term for term and in
    // its evaluation order, so references computed from its equations match to rounding.
    const double a = std::clamp(double(action[0]), -1.0, 1.0);
    const double force = params_.force_mag * a;
    const double x = s_[0], x_dot = s_[1], theta = s_[2], theta_dot = s_[3];
    const double total_mass = params_.masspole + params_.masscart;
    const double polemass_length = params_.masspole * params_.length;
    const double costheta = std::cos(theta), sintheta = std::sin(theta);
    const double temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass;
    const double thetaacc =
        (params_.gravity * sintheta - costheta * temp) /
        (params_.length * (4.0 / 3.0 - params_.masspole * (costheta * costheta) / total_mass));
    const double xacc = temp - polemass_length * thetaacc * costheta / total_mass;
    s_[0] = x + params_.tau * x_dot;
    s_[1] = x_dot + params_.tau * xacc;
    s_[2] = theta + params_.tau * theta_dot;
    s_[3] = theta_dot + params_.tau * thetaacc;
    observe(next_obs, barrier, lyapunov);

    StepOutcome out;
    out.terminated = std::abs(s_[0]) > params_.x_threshold || std::abs(s_[2]) > theta_threshold_;
    out.collided = false;
    // A step that leaves the safe set is a failure wherever the cart is.
    out.goal_reached =
        !out.terminated && std::abs(s_[0] - params_.target_x) <= params_.target_tolerance;
    return out;
}

std::string CartPole::describe() const {
    std::string j = "{\"env\":\"cartpole\",\"state\":{";
    j += "\"x\":" + json_number(s_[0]);
    j += ",\"v\":" + json_number(s_[1]);
    j += ",\"theta\":" + json_number(s_[2]);
    j += ",\"omega\":" + json_number(s_[3]);
    j += "},\"x_threshold\":" + json_number(params_.x_threshold);
    j += ",\"theta_threshold\":" + json_number(theta_threshold_);
    j += ",\"target_x\":" + json_number(params_.target_x);
    j += ",\"target_tolerance\":" + json_number(params_.target_tolerance);
    j += "}";
    return j;
}

}  // namespace sim
}  // namespace cac
