// The AUV pool's geometry, all of it FCL's: the obstacle and wall boxes as collision
// objects in a broadphase manager, the hull box, contact, clearance and the range finder.
// The world is planar: every box has the same height and centre z = 0, so FCL's 3-D tests
// answer the 2-D questions. Everything is made once at construction; moving the hull,
// scanning and checking contact allocate nothing.
#ifndef CAC_SIM_AUV_WORLD_H
#define CAC_SIM_AUV_WORLD_H

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/collision_request.h>
#include <fcl/narrowphase/collision_result.h>

#include <memory>
#include <vector>

namespace cac {
namespace sim {

// A planar box: centre, full side lengths along its own axes, yaw (counter-clockwise).
struct Box2 {
    double x = 0, y = 0;
    double length = 1, width = 1;  // along the box's x and y axes
    double yaw = 0;
};

// A box as the ray test wants it: centre, half sides and its rotation's cosine and sine,
// computed once per placement rather than once per beam.
struct BoxFrame {
    double x = 0, y = 0, hx = 0.5, hy = 0.5, c = 1, s = 0;
};
BoxFrame frame_of(const Box2 &box);

class AuvWorld {
  public:
    // A square pool [-half_size, half_size]^2 with walls of `wall_thickness` outside it,
    // room for `n_obstacles` obstacles, and a hull of the given length and width.
    AuvWorld(double half_size, double wall_thickness, size_t n_obstacles, double hull_length,
             double hull_width);
    AuvWorld(const AuvWorld &) = delete;
    AuvWorld &operator=(const AuvWorld &) = delete;

    // Places every obstacle (obstacles.size() == n_obstacles()) and refits the broadphase.
    void set_obstacles(const std::vector<Box2> &obstacles);
    // Places obstacle i for point_clearance() only; refit() makes the broadphase see it.
    void set_obstacle(size_t i, const Box2 &obstacle);
    void refit();
    void set_hull(double x, double y, double yaw);

    size_t n_obstacles() const { return obstacles_.size(); }
    const std::vector<Box2> &obstacles() const { return obstacles_; }
    const std::vector<Box2> &walls() const { return walls_; }
    // Obstacles then walls, as the ray test sees them.
    const std::vector<BoxFrame> &frames() const { return frames_; }
    double half_size() const { return half_size_; }

    // FCL contact between the hull (at its last set_hull pose) and any obstacle or wall.
    bool hull_collides() const;
    // Distance from the hull to the nearest obstacle or wall: 0 in FCL contact, else exact
    // planar rectangle distance (FCL's GJK box-box distance is too coarse here).
    double hull_clearance() const;
    // FCL distance from the point (x, y) to obstacle i's surface (0 inside it).
    double point_clearance(size_t obstacle, double x, double y) const;

    // Range along the ray from (x, y) at angle `angle` to the first obstacle or wall
    // surface, capped at max_range (also when nothing is hit). Candidates come from the
    // broadphase (boxes whose AABB meets the beam's), the range from an exact ray/rectangle
    // intersection. A ray that starts inside a box reads 0.
    double ray_range(double x, double y, double angle, double max_range) const;

  private:
    using Manager = fcl::DynamicAABBTreeCollisionManager<double>;
    using Object = fcl::CollisionObject<double>;

    double half_size_;
    Box2 hull_box_;  // the hull's size and its last set_hull pose
    std::vector<Box2> obstacles_, walls_;
    // Boxes in the broadphase, obstacles first then walls; the index of each box is its
    // object's user data so callbacks can find the exact rectangle.
    std::vector<Box2> boxes_;
    std::vector<BoxFrame> frames_;                           // frames_[i] = frame_of(boxes_[i])
    std::vector<std::shared_ptr<fcl::Box<double>>> shapes_;  // objects_[i]'s box
    std::vector<std::unique_ptr<Object>> objects_;
    std::unique_ptr<Manager> manager_;
    std::unique_ptr<Object> hull_;
    // The beam is a thin box moved to each ray; mutable because a scan is logically const.
    std::unique_ptr<Object> beam_;
    std::shared_ptr<fcl::Box<double>> beam_shape_;
    std::unique_ptr<Object> probe_;                  // a point (sphere of radius 0) for clearances
    fcl::CollisionRequest<double> contact_request_;  // one contact, no contact points
    mutable fcl::CollisionResult<double> contact_result_;
};

// The exact range along a ray (origin o, unit direction u) to a rectangle's boundary, or
// +infinity when the ray misses it; 0 when o is inside. Exposed for tests and benchmarks.
double ray_box_range(const BoxFrame &box, double ox, double oy, double ux, double uy);
inline double ray_box_range(const Box2 &box, double ox, double oy, double ux, double uy) {
    return ray_box_range(frame_of(box), ox, oy, ux, uy);
}

}  // namespace sim
}  // namespace cac

#endif
