// The AUV pool of docs/method.md ("The built-in environments"): a planar stand-in for
// HoloOcean's HoveringAUV crossing a square pool between cubic obstacles. The geometry
// (contact, clearance, range finder) is FCL's, in sim/auv_world.h; this file holds the layout
// sampling, the PD speed and yaw-rate tracking, the observation, the barrier and the Lyapunov
// function.
#ifndef CAC_SIM_AUV_POOL_H
#define CAC_SIM_AUV_POOL_H

#include <memory>
#include <string>
#include <vector>

#include "core/common/options.h"
#include "core/common/rng.h"
#include "sim/auv_world.h"
#include "sim/env.h"

namespace cac {
namespace sim {

struct AuvPoolParams {
    double half_size = 5.0;       // pool [-half_size, half_size]^2, metres
    double wall_thickness = 1.0;  // walls lie outside the pool
    uint32_t obstacles = 9;
    double obstacle_size = 1.0;        // cube side
    double obstacle_margin = 0.5;      // obstacle centres at least this far inside the walls
    double start_clearance = 1.5;      // start at least this far from every obstacle
    double goal_clearance = 1.0;       // goal at least this far from every obstacle
    double start_offset = 1.0;         // start corner: this far from both walls
    double heading_spread_deg = 30.0;  // start heading: toward the centre +- this
    int start_corner = -1;             // -1: drawn; 0..3: (-,-), (+,-), (+,+), (-,+)
    double goal_wall_margin = 0.5;     // goal at least this far from the walls
    double goal_radius = 1.5;          // reached when the distance is below this
    double hull_length = 0.6, hull_width = 0.5;
    double dt = 1.0 / 30.0;
    double speed_ref = 0.9;  // forward speed command, m/s
    double speed_kp = 2.0, speed_kd = 0.05;
    double yaw_kp = 5.0, yaw_kd = 0.05;
    double max_accel = 1.0;      // m/s^2
    double max_yaw_accel = 2.0;  // rad/s^2
    double max_yaw_rate = 1.0;   // command r_c = max_yaw_rate * clip(a, -1, 1), rad/s
    uint32_t beams = 9;
    double beam_spread_deg = 120.0;  // beams from -spread/2 to +spread/2 around the heading
    double max_range = 10.0;
    double safety_distance = 1.0;  // h = barrier_scale (min d^2 - safety_distance^2)
    // d of the barrier: the shortest beam (false, the paper's) or the hull's true clearance
    // to every obstacle and wall (true), which also sees obstacles beside the vehicle,
    // outside the beams. A training signal only: the observation is the same.
    bool clearance_barrier = false;
    // If K > 0 the observation also carries the scan of K steps before (the first scan of
    // the episode until there is one), so that obstacles that left the beams' spread stay in
    // view for a while (an ablation; 0, the paper's observation).
    uint32_t previous_scan = 0;
    // One step holds its command for this many periods of dt, so that one decision of the
    // policy can matter; the observation, barrier and Lyapunov value are those at the end,
    // contact and the goal are checked at every period (1, the paper's). previous_scan
    // counts steps, so it then looks back K * action_repeat periods.
    uint32_t action_repeat = 1;
    double barrier_scale = 5.0;
    // Steps (decisions). auv_pool_params' default is 2000 / action_repeat rounded up; a host
    // that fills these fields itself sets it.
    uint32_t max_steps = 2000;
    uint32_t max_layout_draws = 100000;  // rejection-sampling draws per obstacle
};

// The vehicle's state: pose, forward speed, yaw rate and the last tracking errors (for the
// D terms).
struct AuvState {
    double x = 0, y = 0, yaw = 0, speed = 0, yaw_rate = 0;
    double speed_error = 0, yaw_rate_error = 0;
};

class AuvPool : public Env {
  public:
    explicit AuvPool(const AuvPoolParams &params);

    size_t obs_dim() const override {
        return 8 + size_t(params_.beams) * (params_.previous_scan > 0 ? 2 : 1);
    }
    size_t act_dim() const override { return 1; }
    size_t n_barriers() const override { return 1; }
    uint32_t max_episode_steps() const override { return params_.max_steps; }
    void reset(uint64_t seed, float *obs, float *barrier, float *lyapunov) override;
    StepOutcome step(const float *action, float *next_obs, float *barrier,
                     float *lyapunov) override;
    std::string describe() const override;
    EnvKind kind() const override { return EnvKind::auv_pool; }

    // The restorable state: the AuvState fields in their order, the step count, the
    // collided flag, start (x, y), goal (x, y), the obstacle count, then each obstacle's
    // x, y, length, width, yaw; with previous_scan=K, the K last scans (oldest first, beams
    // ranges each, in metres). Outside the world: a position outside the pool, a hull in
    // contact, a wrong obstacle count, an obstacle of no size or a range outside
    // [0, max_range].
    size_t state_size() const override {
        return kStateHead + 5 * size_t(params_.obstacles) + past_.size();
    }
    void get_state(double *state) const override;
    void set_state(const double *state, float *obs, float *barrier, float *lyapunov) override;

    // For tests and hosts that build a layout by hand: the obstacles (params().obstacles of
    // them), the goal and the vehicle state; then observe() gives what reset would.
    void set_layout(const std::vector<Box2> &obstacles, double goal_x, double goal_y);
    void set_state(const AuvState &state);
    void observe(float *obs, float *barrier, float *lyapunov) const;

    const AuvState &state() const { return s_; }
    const AuvWorld &world() const { return world_; }
    const AuvPoolParams &params() const { return params_; }
    double goal_x() const { return goal_x_; }
    double goal_y() const { return goal_y_; }
    // Beam angle k relative to the heading, radians.
    double beam_angle(size_t k) const { return beam_angles_[k]; }
    // The current ranges (as in the observation, in metres), refreshed by every state change.
    const double *ranges() const { return ranges_.data(); }

  private:
    static constexpr size_t kStateHead = 14;  // the entries before the obstacles

    void scan();
    // The vehicle to `state`, with the contact flag, without a new scan.
    void move_to(const AuvState &state);
    // One period dt of the PD tracking and the kinematics under the yaw-rate command.
    AuvState advance(double yaw_rate_cmd) const;
    void check_state_values(const double *state) const;
    void check_obstacles(const double *state) const;
    // Moves the world to the obstacles and vehicle of `state`; false (and the world back
    // where it was) when the hull would be in contact.
    bool place_without_contact(const double *state);
    void sample_layout(Rng &rng);

    AuvPoolParams params_;
    AuvWorld world_;
    AuvState s_;
    double start_x_ = 0, start_y_ = 0, goal_x_ = 0, goal_y_ = 0;
    std::vector<double> beam_angles_, ranges_;
    // previous_scan=K: the last K scans, a ring whose oldest entry starts at past_head_.
    std::vector<double> past_;
    size_t past_head_ = 0;
    void fill_past();
    void push_past();
    uint32_t steps_ = 0;
    bool collided_ = false;
};

// Reads the auv_pool keys of include/cac/cac.h (leaves finish() to the caller). Throws
// cac::Error(CAC_ERR_INVALID_ARG) naming the key.
AuvPoolParams auv_pool_params(Options &options);
std::unique_ptr<Env> make_auv_pool(Options &options);

}  // namespace sim
}  // namespace cac

#endif
