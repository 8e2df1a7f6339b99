#include "sim/auv_pool.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "sim/json.h"

namespace cac {
namespace sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Wraps an angle into (-pi, pi].
double wrap_angle(double a) {
    a = std::remainder(a, 2 * kPi);
    return a <= -kPi ? a + 2 * kPi : a;
}

// Corner k's signs: 0 (-,-), 1 (+,-), 2 (+,+), 3 (-,+), counter-clockwise from bottom left.
void corner_signs(int k, double *sx, double *sy) {
    *sx = (k == 1 || k == 2) ? 1.0 : -1.0;
    *sy = (k >= 2) ? 1.0 : -1.0;
}

AuvState auv_state_of(const double *v) {
    AuvState s;
    s.x = v[0];
    s.y = v[1];
    s.yaw = v[2];
    s.speed = v[3];
    s.yaw_rate = v[4];
    s.speed_error = v[5];
    s.yaw_rate_error = v[6];
    return s;
}

// Obstacle i's entries start at v[5 i]: x, y, length, width, yaw.
std::vector<Box2> obstacles_of(const double *v, size_t n) {
    std::vector<Box2> boxes(n);
    for (size_t i = 0; i < n; ++i, v += 5) boxes[i] = Box2{v[0], v[1], v[2], v[3], v[4]};
    return boxes;
}

}  // namespace

AuvPoolParams auv_pool_params(Options &o) {
    AuvPoolParams p;
    p.half_size = o.get_positive("pool_half_size", 5.0, 1e4);
    p.wall_thickness = o.get_positive("wall_thickness", 1.0, 1e4);
    p.obstacles = uint32_t(o.get_int("obstacles", 9, 0, 1000));
    p.obstacle_size = o.get_positive("obstacle_size", 1.0, 1e4);
    p.obstacle_margin = o.get_double("obstacle_margin", 0.5, 0.0, p.half_size);
    p.start_clearance = o.get_double("start_clearance", 1.5, 0.0, 1e4);
    p.goal_clearance = o.get_double("goal_clearance", 1.0, 0.0, 1e4);
    p.start_offset = o.get_positive("start_offset", 1.0, p.half_size);
    p.heading_spread_deg = o.get_double("heading_spread_deg", 30.0, 0.0, 180.0);
    p.start_corner = int(o.get_int("start_corner", -1, -1, 3));
    p.goal_wall_margin = o.get_double("goal_wall_margin", 0.5, 0.0, p.half_size);
    p.goal_radius = o.get_positive("goal_radius", 1.5, 1e4);
    p.hull_length = o.get_positive("hull_length", 0.6, 1e3);
    p.hull_width = o.get_positive("hull_width", 0.5, 1e3);
    p.dt = o.get_positive("dt", 1.0 / 30.0, 10.0);
    p.speed_ref = o.get_positive("speed_ref", 0.9, 1e3);
    p.speed_kp = o.get_double("speed_kp", 2.0, 0.0, 1e6);
    p.speed_kd = o.get_double("speed_kd", 0.05, 0.0, 1e6);
    p.yaw_kp = o.get_double("yaw_kp", 5.0, 0.0, 1e6);
    p.yaw_kd = o.get_double("yaw_kd", 0.05, 0.0, 1e6);
    p.max_accel = o.get_positive("max_accel", 1.0, 1e6);
    p.max_yaw_accel = o.get_positive("max_yaw_accel", 2.0, 1e6);
    p.max_yaw_rate = o.get_positive("max_yaw_rate", 1.0, 1e3);
    p.beams = uint32_t(o.get_int("beams", 9, 1, 360));
    p.beam_spread_deg = o.get_double("beam_spread_deg", 120.0, 0.0, 360.0);
    p.max_range = o.get_positive("max_range", 10.0, 1e4);
    p.safety_distance = o.get_double("safety_distance", 1.0, 0.0, 1e4);
    p.barrier_scale = o.get_positive("barrier_scale", 5.0, 1e6);
    const std::string barrier = o.get_string("barrier", "beams");
    if (barrier != "beams" && barrier != "clearance")
        fail(CAC_ERR_INVALID_ARG,
             "auv_pool option 'barrier': '" + barrier + "' is not beams or clearance");
    p.clearance_barrier = barrier == "clearance";
    p.previous_scan = uint32_t(o.get_int("previous_scan", 0, 0, 1000));
    p.action_repeat = uint32_t(o.get_int("action_repeat", 1, 1, 1000));
    // The default episode lasts 2000 periods of dt whatever the repeat.
    p.max_steps = uint32_t(
        o.get_int("max_steps", (2000 + p.action_repeat - 1) / p.action_repeat, 1, 1000000000));
    p.max_layout_draws = uint32_t(o.get_int("max_layout_draws", 100000, 1, 100000000));
    // A start corner outside the pool or a goal square of no area would make reset loop.
    if (p.start_offset >= p.half_size)
        fail(CAC_ERR_INVALID_ARG, "auv_pool option 'start_offset' must be < pool_half_size");
    if (p.goal_wall_margin >= p.half_size)
        fail(CAC_ERR_INVALID_ARG, "auv_pool option 'goal_wall_margin' must be < pool_half_size");
    return p;
}

std::unique_ptr<Env> make_auv_pool(Options &options) {
    return std::make_unique<AuvPool>(auv_pool_params(options));
}

AuvPool::AuvPool(const AuvPoolParams &params)
    : params_(params),
      world_(params.half_size, params.wall_thickness, params.obstacles, params.hull_length,
             params.hull_width),
      beam_angles_(params.beams),
      ranges_(params.beams),
      past_(size_t(params.previous_scan) * params.beams) {
    // A step of no periods would count steps while the vehicle stands still.
    if (params.action_repeat < 1) fail(CAC_ERR_INVALID_ARG, "auv_pool: action_repeat must be >= 1");
    const double spread = params.beam_spread_deg * kPi / 180.0;
    for (uint32_t k = 0; k < params.beams; ++k)
        beam_angles_[k] = params.beams == 1 ? 0.0 : -0.5 * spread + spread * k / (params.beams - 1);
}

void AuvPool::sample_layout(Rng &rng) {
    const AuvPoolParams &p = params_;
    const int corner = p.start_corner >= 0 ? p.start_corner : int(rng.below(4));
    double sx, sy;
    corner_signs(corner, &sx, &sy);
    start_x_ = sx * (p.half_size - p.start_offset);
    start_y_ = sy * (p.half_size - p.start_offset);
    const double spread = p.heading_spread_deg * kPi / 180.0;
    const double heading = std::atan2(-start_y_, -start_x_) + rng.uniform(-spread, spread);

    // The goal: uniform over the diagonal half without the start (sx x + sy y < 0), kept
    // goal_wall_margin from the walls; rejection from the square takes 2 draws on average.
    const double g = p.half_size - p.goal_wall_margin;
    uint32_t draws = 0;
    do {
        if (++draws > p.max_layout_draws)
            fail(CAC_ERR_INVALID_ARG, "auv_pool: no goal position found");
        goal_x_ = rng.uniform(-g, g);
        goal_y_ = rng.uniform(-g, g);
    } while (!(sx * goal_x_ + sy * goal_y_ < 0));

    // Obstacles one at a time, each redrawn until the start and the goal keep their
    // clearances from it (FCL distance from the point to the box).
    const double c = p.half_size - p.obstacle_margin;
    for (size_t i = 0; i < world_.n_obstacles(); ++i) {
        for (draws = 0;; ++draws) {
            if (draws >= p.max_layout_draws)
                fail(CAC_ERR_INVALID_ARG,
                     "auv_pool: obstacle " + std::to_string(i) + " could not be placed in " +
                         std::to_string(p.max_layout_draws) +
                         " draws (obstacles, obstacle_size or the clearances are too large)");
            Box2 b;
            b.x = rng.uniform(-c, c);
            b.y = rng.uniform(-c, c);
            b.length = b.width = p.obstacle_size;
            b.yaw = rng.uniform(-kPi, kPi);
            world_.set_obstacle(i, b);
            if (world_.point_clearance(i, start_x_, start_y_) >= p.start_clearance &&
                world_.point_clearance(i, goal_x_, goal_y_) >= p.goal_clearance)
                break;
        }
    }
    world_.refit();
    AuvState s;
    s.x = start_x_;
    s.y = start_y_;
    s.yaw = wrap_angle(heading);
    s.speed_error = p.speed_ref;  // at rest, commanded to speed_ref
    set_state(s);
}

void AuvPool::reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) {
    Rng rng(seed);
    sample_layout(rng);
    steps_ = 0;
    fill_past();
    observe(obs, barrier, lyapunov);
}

void AuvPool::fill_past() {
    const size_t B = ranges_.size();
    for (size_t i = 0; i < past_.size(); i += B)
        std::copy(ranges_.begin(), ranges_.end(), &past_[i]);
    past_head_ = 0;
}

void AuvPool::push_past() {
    if (past_.empty()) return;
    std::copy(ranges_.begin(), ranges_.end(), &past_[past_head_]);
    past_head_ = (past_head_ + ranges_.size()) % past_.size();
}

void AuvPool::set_layout(const std::vector<Box2> &obstacles, double goal_x, double goal_y) {
    if (obstacles.size() != world_.n_obstacles())
        fail(CAC_ERR_INVALID_ARG, "obstacles: expected " + std::to_string(world_.n_obstacles()));
    world_.set_obstacles(obstacles);
    goal_x_ = goal_x;
    goal_y_ = goal_y;
    set_state(s_);
}

void AuvPool::move_to(const AuvState &state) {
    s_ = state;
    world_.set_hull(s_.x, s_.y, s_.yaw);
    collided_ = world_.hull_collides();
}

void AuvPool::set_state(const AuvState &state) {
    move_to(state);
    scan();
}

void AuvPool::get_state(double *state) const {
    const double head[kStateHead] = {s_.x,
                                     s_.y,
                                     s_.yaw,
                                     s_.speed,
                                     s_.yaw_rate,
                                     s_.speed_error,
                                     s_.yaw_rate_error,
                                     double(steps_),
                                     collided_ ? 1.0 : 0.0,
                                     start_x_,
                                     start_y_,
                                     goal_x_,
                                     goal_y_,
                                     double(world_.n_obstacles())};
    std::copy(head, head + kStateHead, state);
    double *v = state + kStateHead;
    for (const Box2 &b : world_.obstacles()) {
        const double box[5] = {b.x, b.y, b.length, b.width, b.yaw};
        v = std::copy(box, box + 5, v);
    }
    v = std::copy(past_.begin() + std::ptrdiff_t(past_head_), past_.end(), v);
    std::copy(past_.begin(), past_.begin() + std::ptrdiff_t(past_head_), v);
}

void AuvPool::check_state_values(const double *v) const {
    const double h = params_.half_size;
    require_within(v[0], h, "x", "the pool's half size");
    require_within(v[1], h, "y", "the pool's half size");
    require_within(v[2], kPi, "yaw", "pi");
    // The step's PD terms and the observation's velocities must stay finite.
    const char *rates[4] = {"speed", "yaw_rate", "speed_error", "yaw_rate_error"};
    for (int i = 0; i < 4; ++i) require_float_range(v[3 + i], rates[i]);
    require_float_range(v[3] * std::cos(v[2]) / params_.speed_ref, "speed");
    require_float_range(v[3] * std::sin(v[2]) / params_.speed_ref, "speed");
    require_count(v[7], double(UINT32_MAX), "env_steps");
    if (require_count(v[8], 1, "collided") != 0)
        fail(CAC_ERR_INVALID_ARG,
             "state collided: 1, a collision ends the episode and cannot be restored");
    require_within(v[9], h, "start_x", "the pool's half size");
    require_within(v[10], h, "start_y", "the pool's half size");
    require_within(v[11], h, "goal_x", "the pool's half size");
    require_within(v[12], h, "goal_y", "the pool's half size");
    if (v[13] != double(params_.obstacles))
        fail(CAC_ERR_INVALID_ARG, "state obstacles: " + json_number(v[13]) +
                                      " is not this environment's obstacle count (" +
                                      std::to_string(params_.obstacles) + ")");
    check_obstacles(v + kStateHead);
    const double *past = v + kStateHead + 5 * size_t(params_.obstacles);
    for (size_t i = 0; i < past_.size(); ++i)
        if (!(past[i] >= 0 && past[i] <= params_.max_range))
            fail(CAC_ERR_INVALID_ARG, "state previous scan[" + std::to_string(i) +
                                          "]: " + json_number(past[i]) +
                                          " is not a range in [0, max_range]");
}

void AuvPool::check_obstacles(const double *v) const {
    for (size_t i = 0; i < params_.obstacles; ++i, v += 5) {
        const std::string name = "obstacle[" + std::to_string(i) + "].";
        require_within(v[0], params_.half_size, (name + "x").c_str(), "the pool's half size");
        require_within(v[1], params_.half_size, (name + "y").c_str(), "the pool's half size");
        for (int k : {2, 3})
            if (!(v[k] > 0))
                fail(CAC_ERR_INVALID_ARG, "state " + name + (k == 2 ? "length: " : "width: ") +
                                              json_number(v[k]) + " is not positive");
    }
}

bool AuvPool::place_without_contact(const double *state) {
    // Contact is FCL's, so the world itself answers it; on contact the previous obstacles
    // and vehicle go back, which gives the same geometry, ranges and flag as before.
    const std::vector<Box2> old_obstacles = world_.obstacles();
    const AuvState old_state = s_;
    const bool old_collided = collided_;
    world_.set_obstacles(obstacles_of(state + kStateHead, world_.n_obstacles()));
    set_state(auv_state_of(state));
    if (!collided_) return true;
    world_.set_obstacles(old_obstacles);
    set_state(old_state);
    collided_ = old_collided;
    return false;
}

void AuvPool::set_state(const double *state, float *obs, float *barrier, float *lyapunov) {
    check_state_values(state);
    if (!place_without_contact(state))
        fail(CAC_ERR_INVALID_ARG,
             "state x, y, yaw: the hull is in contact with an obstacle or a wall (a collision "
             "ends the episode and cannot be restored)");
    steps_ = uint32_t(state[7]);
    start_x_ = state[9];
    start_y_ = state[10];
    goal_x_ = state[11];
    goal_y_ = state[12];
    const double *past = state + kStateHead + 5 * size_t(params_.obstacles);
    std::copy(past, past + past_.size(), past_.begin());
    past_head_ = 0;
    observe(obs, barrier, lyapunov);
}

void AuvPool::scan() {
    for (size_t k = 0; k < ranges_.size(); ++k)
        ranges_[k] = world_.ray_range(s_.x, s_.y, s_.yaw + beam_angles_[k], params_.max_range);
}

void AuvPool::observe(float *obs, float *barrier, float *lyapunov) const {
    const AuvPoolParams &p = params_;
    const size_t B = ranges_.size();
    double dmin = p.max_range;
    for (size_t k = 0; k < B; ++k) {
        obs[k] = float(ranges_[k] / p.max_range);
        dmin = std::min(dmin, ranges_[k]);
    }
    obs[B + 0] = float(s_.yaw_rate);
    obs[B + 1] = float(s_.speed * std::cos(s_.yaw) / p.speed_ref);
    obs[B + 2] = float(s_.speed * std::sin(s_.yaw) / p.speed_ref);
    obs[B + 3] = float(s_.x / p.half_size);
    obs[B + 4] = float(s_.y / p.half_size);
    obs[B + 5] = float(s_.yaw / kPi);
    obs[B + 6] = float(goal_x_ / p.half_size);
    obs[B + 7] = float(goal_y_ / p.half_size);
    if (!past_.empty()) {
        const double *oldest = &past_[past_head_];  // the scan of previous_scan steps before
        for (size_t k = 0; k < B; ++k) obs[B + 8 + k] = float(oldest[k] / p.max_range);
    }
    if (p.clearance_barrier) dmin = world_.hull_clearance();
    // In contact the distance to the obstacle is 0, whatever the beams see (a side contact
    // can lie between beams): the barrier must call every collision unsafe.
    if (collided_) dmin = 0.0;
    barrier[0] = float(p.barrier_scale * (dmin * dmin - p.safety_distance * p.safety_distance));
    const double ex = s_.x - goal_x_, ey = s_.y - goal_y_;
    *lyapunov = float(ex * ex + ey * ey);
}

AuvState AuvPool::advance(double yaw_rate_cmd) const {
    const AuvPoolParams &p = params_;
    // PD tracking of speed and yaw rate on the errors, the D term from the error's change
    // over the period, then the acceleration limits.
    const double ev = p.speed_ref - s_.speed, er = yaw_rate_cmd - s_.yaw_rate;
    const double accel = std::clamp(p.speed_kp * ev + p.speed_kd * (ev - s_.speed_error) / p.dt,
                                    -p.max_accel, p.max_accel);
    const double yaw_accel = std::clamp(p.yaw_kp * er + p.yaw_kd * (er - s_.yaw_rate_error) / p.dt,
                                        -p.max_yaw_accel, p.max_yaw_accel);
    // Semi-implicit Euler: the rates first, then the pose moves with the new rates.
    AuvState n = s_;
    n.speed_error = ev;
    n.yaw_rate_error = er;
    n.speed += accel * p.dt;
    n.yaw_rate += yaw_accel * p.dt;
    n.yaw = wrap_angle(n.yaw + n.yaw_rate * p.dt);
    n.x += n.speed * std::cos(n.yaw) * p.dt;
    n.y += n.speed * std::sin(n.yaw) * p.dt;
    return n;
}

StepOutcome AuvPool::step(const float *action, float *next_obs, float *barrier, float *lyapunov) {
    const AuvPoolParams &p = params_;
    const double yaw_rate_cmd = p.max_yaw_rate * std::clamp(double(action[0]), -1.0, 1.0);
    push_past();
    StepOutcome out;
    for (uint32_t k = 0; k < p.action_repeat; ++k) {
        move_to(advance(yaw_rate_cmd));
        const double ex = s_.x - goal_x_, ey = s_.y - goal_y_;  // in double, not the float l
        out.collided = collided_;
        out.goal_reached = !collided_ && ex * ex + ey * ey < p.goal_radius * p.goal_radius;
        if (out.collided || out.goal_reached) break;
    }
    scan();
    ++steps_;
    observe(next_obs, barrier, lyapunov);
    out.terminated = out.collided || out.goal_reached;
    return out;
}

std::string AuvPool::describe() const {
    const AuvPoolParams &p = params_;
    std::string j = "{\"env\":\"auv_pool\",\"pool\":{\"half_size\":" + json_number(p.half_size);
    j += ",\"wall_thickness\":" + json_number(p.wall_thickness) + "}";
    j += ",\"obstacles\":[";
    const std::vector<Box2> &obstacles = world_.obstacles();
    for (size_t i = 0; i < obstacles.size(); ++i) {
        const Box2 &b = obstacles[i];
        if (i) j += ",";
        j += "{\"x\":" + json_number(b.x) + ",\"y\":" + json_number(b.y) +
             ",\"length\":" + json_number(b.length) + ",\"width\":" + json_number(b.width) +
             ",\"yaw\":" + json_number(b.yaw) + "}";
    }
    j += "],\"vehicle\":{\"x\":" + json_number(s_.x) + ",\"y\":" + json_number(s_.y) +
         ",\"yaw\":" + json_number(s_.yaw) + ",\"speed\":" + json_number(s_.speed) +
         ",\"yaw_rate\":" + json_number(s_.yaw_rate) + ",\"length\":" + json_number(p.hull_length) +
         ",\"width\":" + json_number(p.hull_width) +
         ",\"collided\":" + (collided_ ? "true" : "false") +
         ",\"clearance\":" + json_number(world_.hull_clearance()) + "}";
    j += ",\"start\":{\"x\":" + json_number(start_x_) + ",\"y\":" + json_number(start_y_) + "}";
    j += ",\"goal\":{\"x\":" + json_number(goal_x_) + ",\"y\":" + json_number(goal_y_) +
         ",\"radius\":" + json_number(p.goal_radius) + "}";
    j += ",\"beams\":[";
    for (size_t k = 0; k < ranges_.size(); ++k) {
        if (k) j += ",";
        j += "{\"angle\":" + json_number(beam_angles_[k]) +
             ",\"range\":" + json_number(ranges_[k]) + "}";
    }
    j += "],\"max_range\":" + json_number(p.max_range) + ",\"steps\":" + std::to_string(steps_) +
         "}";
    return j;
}

}  // namespace sim
}  // namespace cac
