#include "envs/obstacle_world.h"

#include <algorithm>
#include <cmath>

#include <btBulletCollisionCommon.h>

#include "core/errors.h"

namespace smarl::envs {

namespace {
// Boxes extend this far above and below the beam plane.
constexpr float kHalfDepth = 1.0f;

// Collects the indices of the obstacles whose broadphase AABB overlaps the query box.
struct CandidateCollector : public btBroadphaseAabbCallback {
  explicit CandidateCollector(std::vector<int>& out) : out(out) {}
  bool process(const btBroadphaseProxy* proxy) override {
    const auto* object = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    out.push_back(object->getUserIndex());
    return true;
  }
  std::vector<int>& out;
};

// This world never runs collision detection: only its broadphase answers AABB queries, so no
// contact manifold or collision algorithm is ever taken from the configuration's pools. Bullet's
// default pools (4096 of each) take 4.4 MB, written through when they are made, in every env
// (an evaluation of 128 episodes peaked at 925 MB); one entry each is enough (beyond a pool
// Bullet falls back to the heap).
btDefaultCollisionConstructionInfo broadphase_only_pools() {
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 1;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 1;
  return info;
}
}  // namespace

struct ObstacleWorld::Impl {
  btDefaultCollisionConfiguration configuration{broadphase_only_pools()};
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &configuration};
  std::vector<Rectangle> rectangles;
  std::vector<std::unique_ptr<btBoxShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> objects;
  std::vector<btTransform> inverse;  // world -> box frame
  std::vector<btVector3> half_extents;
  mutable std::vector<int> candidates;

  void clear() {
    for (auto& object : objects) world.removeCollisionObject(object.get());
    objects.clear();
    shapes.clear();
    inverse.clear();
    half_extents.clear();
    rectangles.clear();
  }

  void query(const Eigen::Vector2f& origin, float reach) const {
    candidates.clear();
    CandidateCollector collector(candidates);
    const btVector3 lo(origin.x() - reach, origin.y() - reach, -kHalfDepth);
    const btVector3 hi(origin.x() + reach, origin.y() + reach, kHalfDepth);
    const_cast<btDbvtBroadphase&>(broadphase).aabbTest(lo, hi, collector);
    // The broadphase's visiting order depends on its tree; the minimum below does not, but keep
    // the candidates sorted so that every later use is order-independent by construction.
    std::sort(candidates.begin(), candidates.end());
  }

  float intersect(int k, const btVector3& from, const btVector3& to) const {
    const btVector3 local_from = inverse[k] * from;
    const btVector3 local_to = inverse[k] * to;
    btScalar param = 1.0f;
    btVector3 normal;
    if (btRayAabb(local_from, local_to, -half_extents[k], half_extents[k], param, normal)) {
      return param;
    }
    return kNoHit;
  }
};

ObstacleWorld::ObstacleWorld() : impl_(std::make_unique<Impl>()) {}
ObstacleWorld::~ObstacleWorld() {
  if (impl_) impl_->clear();
}
ObstacleWorld::ObstacleWorld(ObstacleWorld&&) noexcept = default;
ObstacleWorld& ObstacleWorld::operator=(ObstacleWorld&&) noexcept = default;

void ObstacleWorld::set_obstacles(const std::vector<Rectangle>& obstacles) {
  Impl& m = *impl_;
  m.clear();
  m.rectangles = obstacles;
  for (size_t k = 0; k < obstacles.size(); ++k) {
    const Rectangle& r = obstacles[k];
    const btVector3 half(0.5f * r.width, 0.5f * r.height, kHalfDepth);
    auto shape = std::make_unique<btBoxShape>(half);
    shape->setMargin(0.0f);  // no rounded corners
    btTransform transform;
    transform.setIdentity();
    transform.setOrigin(btVector3(r.center.x(), r.center.y(), 0.0f));
    transform.setRotation(btQuaternion(btVector3(0, 0, 1), r.theta));
    auto object = std::make_unique<btCollisionObject>();
    object->setCollisionShape(shape.get());
    object->setWorldTransform(transform);
    object->setUserIndex(static_cast<int>(k));
    // Static group, masked against static: the broadphase makes no pairs of overlapping boxes
    // (no pair is ever asked for; aabbTest visits every proxy whatever its group).
    m.world.addCollisionObject(object.get(), btBroadphaseProxy::StaticFilter,
                               btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
    m.inverse.push_back(transform.inverse());
    m.half_extents.push_back(half);
    m.shapes.push_back(std::move(shape));
    m.objects.push_back(std::move(object));
  }
  m.world.updateAabbs();
}

const std::vector<Rectangle>& ObstacleWorld::obstacles() const { return impl_->rectangles; }

float ObstacleWorld::cast_ray(const Eigen::Vector2f& from, const Eigen::Vector2f& to) const {
  const Impl& m = *impl_;
  if (m.objects.empty()) return kNoHit;
  const Eigen::Vector2f mid = 0.5f * (from + to);
  m.query(mid, 0.5f * (to - from).norm() + 1e-6f);
  const btVector3 a(from.x(), from.y(), 0.0f), b(to.x(), to.y(), 0.0f);
  float best = kNoHit;
  for (int k : m.candidates) best = std::min(best, m.intersect(k, a, b));
  return best;
}

void ObstacleWorld::scan(const Eigen::Vector2f& origin, float range,
                         const std::vector<Eigen::Vector2f>& directions, float* alphas) const {
  const Impl& m = *impl_;
  std::fill(alphas, alphas + directions.size(), kNoHit);
  if (m.objects.empty()) return;
  m.query(origin, range);
  if (m.candidates.empty()) return;
  const btVector3 from(origin.x(), origin.y(), 0.0f);
  for (size_t b = 0; b < directions.size(); ++b) {
    const Eigen::Vector2f end = origin + range * directions[b];
    const btVector3 to(end.x(), end.y(), 0.0f);
    float best = kNoHit;
    for (int k : m.candidates) best = std::min(best, m.intersect(k, from, to));
    alphas[b] = best;
  }
}

bool ObstacleWorld::inside_any(const Eigen::Vector2f& p) const {
  // Only the boxes whose broadphase AABB holds p can hold it: O(log M) per query instead of a
  // scan of all M obstacles (which made a LiDAR step O(N·M), quadratic at a kept density).
  const Impl& m = *impl_;
  if (m.objects.empty()) return false;
  m.query(p, 1e-6f);
  for (int k : m.candidates) {
    if (m.rectangles[k].inside(p, 0.0f)) return true;
  }
  return false;
}

std::vector<Eigen::Vector2f> lidar_directions(int num_beams) {
  SMARL_CHECK(num_beams > 0, "num_beams must be positive");
  std::vector<Eigen::Vector2f> out(num_beams);
  const float step = 2.0f * static_cast<float>(M_PI) / static_cast<float>(num_beams);
  for (int m = 0; m < num_beams; ++m) {
    const float angle = -static_cast<float>(M_PI) + static_cast<float>(m) * step;
    out[m] = Eigen::Vector2f(std::cos(angle), std::sin(angle));
  }
  return out;
}

}  // namespace smarl::envs
