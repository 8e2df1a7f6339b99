#include "sim/auv_world.h"

#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/common/error.h"

namespace cac {
namespace sim {
namespace {

// Every box spans the same z range, so contact and distance between them are planar.
constexpr double kHeight = 1.0;

fcl::Transform3d planar_pose(double x, double y, double yaw) {
    fcl::Transform3d t = fcl::Transform3d::Identity();
    t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    t.translation() = Eigen::Vector3d(x, y, 0.0);
    return t;
}

void place(fcl::CollisionObjectd &object, const Box2 &b) {
    object.setTransform(planar_pose(b.x, b.y, b.yaw));
    object.computeAABB();
}

std::unique_ptr<fcl::CollisionObjectd> make_box_object(const Box2 &b,
                                                       std::shared_ptr<fcl::Boxd> *shape_out) {
    auto shape = std::make_shared<fcl::Boxd>(b.length, b.width, kHeight);
    if (shape_out) *shape_out = shape;
    return std::make_unique<fcl::CollisionObjectd>(shape, planar_pose(b.x, b.y, b.yaw));
}

size_t box_index(const fcl::CollisionObjectd *o) {
    return reinterpret_cast<size_t>(o->getUserData());
}

struct BeamQuery {
    const std::vector<BoxFrame> *frames;
    const fcl::CollisionObjectd *beam;
    double ox, oy, ux, uy, best;
};

// Called for every broadphase object whose AABB overlaps the beam's: the exact range
// decides. Returning false keeps the traversal going over all candidates.
bool beam_candidate(fcl::CollisionObjectd *a, fcl::CollisionObjectd *b, void *data) {
    auto *q = static_cast<BeamQuery *>(data);
    const fcl::CollisionObjectd *other = (a == q->beam) ? b : a;
    const double t = ray_box_range((*q->frames)[box_index(other)], q->ox, q->oy, q->ux, q->uy);
    q->best = std::min(q->best, t);
    return false;
}

struct ContactQuery {
    const fcl::CollisionRequestd *request;
    fcl::CollisionResultd *result;
    bool hit;
};

bool contact_candidate(fcl::CollisionObjectd *a, fcl::CollisionObjectd *b, void *data) {
    auto *q = static_cast<ContactQuery *>(data);
    q->result->clear();
    fcl::collide(a, b, *q->request, *q->result);
    q->hit = q->result->isCollision();
    return q->hit;  // true stops the traversal at the first contact
}

// The four corners of a box, counter-clockwise.
void corners_of(const Box2 &b, double out[4][2]) {
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    const double hx = 0.5 * b.length, hy = 0.5 * b.width;
    const double u[4][2] = {{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}};
    for (int k = 0; k < 4; ++k) {
        out[k][0] = b.x + c * u[k][0] - s * u[k][1];
        out[k][1] = b.y + s * u[k][0] + c * u[k][1];
    }
}

double point_segment_distance(const double p[2], const double a[2], const double b[2]) {
    const double dx = b[0] - a[0], dy = b[1] - a[1];
    const double len2 = dx * dx + dy * dy;
    double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    return std::hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

// Distance between the boundaries of two disjoint convex polygons: the nearest points of
// two separated convex sets include a vertex of one of them.
double separated_box_distance(const Box2 &p, const Box2 &q) {
    double a[4][2], b[4][2];
    corners_of(p, a);
    corners_of(q, b);
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            best = std::min(best, point_segment_distance(a[i], b[j], b[(j + 1) % 4]));
            best = std::min(best, point_segment_distance(b[j], a[i], a[(i + 1) % 4]));
        }
    return best;
}

}  // namespace

BoxFrame frame_of(const Box2 &box) {
    BoxFrame f;
    f.x = box.x;
    f.y = box.y;
    f.hx = 0.5 * box.length;
    f.hy = 0.5 * box.width;
    f.c = std::cos(box.yaw);
    f.s = std::sin(box.yaw);
    return f;
}

double ray_box_range(const BoxFrame &box, double ox, double oy, double ux, double uy) {
    // Slab method in the box's frame: the ray is inside the box for t in [t_in, t_out].
    const double c = box.c, s = box.s;
    const double dx = ox - box.x, dy = oy - box.y;
    const double p[2] = {c * dx + s * dy, -s * dx + c * dy};
    const double d[2] = {c * ux + s * uy, -s * ux + c * uy};
    const double half[2] = {box.hx, box.hy};
    const double inf = std::numeric_limits<double>::infinity();
    double t_in = -inf, t_out = inf;
    for (int k = 0; k < 2; ++k) {
        if (d[k] == 0.0) {
            if (std::abs(p[k]) > half[k]) return inf;  // parallel to the slab and outside it
            continue;
        }
        double t0 = (-half[k] - p[k]) / d[k], t1 = (half[k] - p[k]) / d[k];
        if (t0 > t1) std::swap(t0, t1);
        t_in = std::max(t_in, t0);
        t_out = std::min(t_out, t1);
    }
    if (t_in > t_out || t_out < 0.0) return inf;
    return std::max(t_in, 0.0);
}

AuvWorld::AuvWorld(double half_size, double wall_thickness, size_t n_obstacles, double hull_length,
                   double hull_width)
    : half_size_(half_size),
      hull_box_{0, 0, hull_length, hull_width, 0},
      obstacles_(n_obstacles),
      manager_(std::make_unique<Manager>()) {
    // Walls outside the pool, long enough to close the corners.
    const double w = wall_thickness, c = half_size + 0.5 * w, len = 2 * half_size + 2 * w;
    walls_ = {{c, 0, w, len, 0}, {-c, 0, w, len, 0}, {0, c, len, w, 0}, {0, -c, len, w, 0}};
    boxes_ = obstacles_;
    boxes_.insert(boxes_.end(), walls_.begin(), walls_.end());
    for (const Box2 &b : boxes_) frames_.push_back(frame_of(b));
    for (size_t i = 0; i < boxes_.size(); ++i) {
        shapes_.emplace_back();
        objects_.push_back(make_box_object(boxes_[i], &shapes_.back()));
        objects_.back()->setUserData(reinterpret_cast<void *>(i));
    }
    std::vector<fcl::CollisionObjectd *> raw;
    for (auto &o : objects_) raw.push_back(o.get());
    manager_->registerObjects(raw);
    manager_->setup();
    hull_ = make_box_object(hull_box_, nullptr);
    // The beam's stand-in for the broadphase is its axis-aligned bounding box, an unrotated
    // FCL box resized to each ray (FCL bounds rotated objects by a sphere, which would cull
    // nothing). It is a little taller than the world so every box overlaps it in z.
    beam_shape_ = std::make_shared<fcl::Boxd>(1.0, 1.0, 2 * kHeight);
    beam_ = std::make_unique<Object>(beam_shape_, fcl::Transform3d::Identity());
    probe_ =
        std::make_unique<Object>(std::make_shared<fcl::Sphered>(0.0), fcl::Transform3d::Identity());
    contact_result_.clear();
}

void AuvWorld::set_obstacles(const std::vector<Box2> &obstacles) {
    if (obstacles.size() != obstacles_.size())
        fail(CAC_ERR_INTERNAL, "auv_pool: obstacle count changed");
    for (size_t i = 0; i < obstacles.size(); ++i) set_obstacle(i, obstacles[i]);
    refit();
}

void AuvWorld::set_obstacle(size_t i, const Box2 &b) {
    if (i >= obstacles_.size()) fail(CAC_ERR_INTERNAL, "auv_pool: obstacle index");
    obstacles_[i] = b;
    boxes_[i] = b;
    frames_[i] = frame_of(b);
    shapes_[i]->side = Eigen::Vector3d(b.length, b.width, kHeight);
    shapes_[i]->computeLocalAABB();
    place(*objects_[i], b);
}

void AuvWorld::refit() {
    manager_->update();
}

void AuvWorld::set_hull(double x, double y, double yaw) {
    hull_box_.x = x;
    hull_box_.y = y;
    hull_box_.yaw = yaw;
    hull_->setTransform(planar_pose(x, y, yaw));
    hull_->computeAABB();
}

bool AuvWorld::hull_collides() const {
    ContactQuery q{&contact_request_, &contact_result_, false};
    manager_->collide(hull_.get(), &q, contact_candidate);
    return q.hit;
}

double AuvWorld::hull_clearance() const {
    // Contact is FCL's; the distance is exact planar geometry. FCL's box-box distance goes
    // through GJK, which for these coplanar boxes overestimated about one pose in 1e4 by up
    // to 0.1 m (libccd and FCL's own solver alike), too coarse for a clearance.
    if (hull_collides()) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (const Box2 &b : boxes_) best = std::min(best, separated_box_distance(hull_box_, b));
    return best;
}

double AuvWorld::point_clearance(size_t obstacle, double x, double y) const {
    if (obstacle >= obstacles_.size()) fail(CAC_ERR_INTERNAL, "auv_pool: obstacle index");
    probe_->setTransform(planar_pose(x, y, 0.0));
    probe_->computeAABB();
    fcl::DistanceRequestd request;
    fcl::DistanceResultd result;
    fcl::distance(probe_.get(), objects_[obstacle].get(), request, result);
    return std::max(result.min_distance, 0.0);
}

double AuvWorld::ray_range(double x, double y, double angle, double max_range) const {
    const double ux = std::cos(angle), uy = std::sin(angle);
    const double ex = x + max_range * ux, ey = y + max_range * uy;
    // A floor on the width keeps axis-parallel beams from having an empty box.
    constexpr double kMinWidth = 1e-9;
    beam_shape_->side =
        Eigen::Vector3d(std::abs(ex - x) + kMinWidth, std::abs(ey - y) + kMinWidth, 2 * kHeight);
    beam_shape_->computeLocalAABB();
    fcl::Transform3d t = fcl::Transform3d::Identity();
    t.translation() = Eigen::Vector3d(0.5 * (x + ex), 0.5 * (y + ey), 0.0);
    beam_->setTransform(t);
    beam_->computeAABB();
    BeamQuery q{&frames_, beam_.get(), x, y, ux, uy, max_range};
    manager_->collide(beam_.get(), &q, beam_candidate);
    return std::min(q.best, max_range);
}

}  // namespace sim
}  // namespace cac
