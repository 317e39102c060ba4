#include "envs/contact/planar_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include <BulletCollision/CollisionDispatch/btSimulationIslandManager.h>
#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <LinearMath/btPoolAllocator.h>
#include <LinearMath/btQuickprof.h>
#include <btBulletDynamicsCommon.h>

#include "core/errors.h"
#include "envs/contact/compound_pair_algorithm.h"
#include "envs/contact/frictionless_contact_solver.h"
#include "envs/contact/planar_dynamics_world.h"
#include "envs/contact/world_arena.h"

namespace smarl::envs::contact {

namespace {
constexpr float kHalfDepth = 0.1f;
// Box collision margin: Bullet's default (0.04) would round the corners of 0.02-thick walls away.
constexpr float kBoxMargin = 0.001f;

// Bullet's profiler keeps global per-thread trees; the envs step worlds on several threads, so
// every world turns it off (once per process).
void no_enter(const char*) {}
void no_leave() {}
void disable_bullet_profiler() {
  static std::once_flag once;
  std::call_once(once, [] {
    btSetCustomEnterProfileZoneFunc(&no_enter);
    btSetCustomLeaveProfileZoneFunc(&no_leave);
  });
}

// One-element pools: beyond its pools Bullet allocates manifolds and collision algorithms through
// btAlignedAlloc, which puts them in the world's arena, and the arena reuses freed blocks by size
// as a pool would. Pools of 64 (Bullet's default is 4096) were 68 kB of a world's 115 kB, mostly
// never touched, between the objects a step reads.
btDefaultCollisionConstructionInfo small_pools() {
  btDefaultCollisionConstructionInfo info;
  info.m_defaultMaxPersistentManifoldPoolSize = 1;
  info.m_defaultMaxCollisionAlgorithmPoolSize = 1;
  return info;
}

std::unique_ptr<btBoxShape> box_shape(const Eigen::Vector2f& half) {
  auto shape = std::make_unique<btBoxShape>(btVector3(half.x(), half.y(), kHalfDepth));
  shape->setMargin(std::min(kBoxMargin, 0.5f * std::min(half.x(), half.y())));
  return shape;
}

btTransform planar_transform(const Eigen::Vector2f& p, float angle) {
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(p.x(), p.y(), 0));
  t.setRotation(btQuaternion(btVector3(0, 0, 1), angle));
  return t;
}
}  // namespace

struct PlanarWorld::Impl {
  BT_DECLARE_ALIGNED_ALLOCATOR();  // in the world's arena with the rest of its objects
  struct Body {
    std::vector<std::unique_ptr<btCollisionShape>> shapes;  // the body's shape last
    std::unique_ptr<btRigidBody> body;
    Motion motion = Motion::kStatic;
    float max_angular_speed = std::numeric_limits<float>::infinity();
  };

  btDefaultCollisionConfiguration configuration{small_pools()};
  btSphereBoxCollisionAlgorithm::CreateFunc sphere_box, box_sphere;
  CompoundPairAlgorithm::CreateFunc compound_other{false}, other_compound{true};
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  // Made in the constructor from the members above.
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  const FrictionlessContactSolver* frictionless_solver = nullptr;  // solver, for kPlanar
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  std::vector<Body, ArenaAllocator<Body>> bodies;
  bool detached = false;  // bodies removed by restart(), re-added by the next step()
  bool bullet_defaults = false;  // BulletPipeline::kBulletDefaults
  float last_dt = 0.0f;

  explicit Impl(BulletPipeline pipeline)
      : bullet_defaults(pipeline == BulletPipeline::kBulletDefaults) {
    if (pipeline == BulletPipeline::kPlanar) {
      auto planar = std::make_unique<FrictionlessContactSolver>();
      frictionless_solver = planar.get();
      solver = std::move(planar);
      world = std::make_unique<PlanarDynamicsWorld>(&dispatcher, &broadphase, solver.get(),
                                                    &configuration);
    } else {
      solver = std::make_unique<btSequentialImpulseConstraintSolver>();
      world = std::make_unique<btDiscreteDynamicsWorld>(&dispatcher, &broadphase, solver.get(),
                                                        &configuration);
    }
    world->setGravity(btVector3(0, 0, 0));
    if (pipeline != BulletPipeline::kBulletDefaults) {
      // One solve of all the world's contacts, in the dispatcher's order, instead of one per
      // simulation island in island order. Bullet batches the islands of a world this small into
      // one solve anyway (until a batch holds m_minimumSolverBatchSize = 128 manifolds and
      // joints), so the solver gets the same rows and iterations and only visits them in another
      // order. Bullet's island passes then do nothing, and PlanarDynamicsWorld leaves them out
      // (~7% of a substep).
      world->getSimulationIslandManager()->setSplitIslands(false);
      // Static bodies' AABBs when they are added or set (set_state), not at every step: Bullet's
      // default recomputes them and moves the static proxies into the broadphase's dynamic tree.
      // Both change the order in which the solver visits the contacts, so the trajectory differs
      // from Bullet's defaults at the solver's tolerance (2.1e-4 at most in the 200-step gold
      // trajectory; docs/envs.md): the same physics, solved in another order.
      world->setForceUpdateAllAabbs(false);
    }
    // Disc-box pairs (agents against boxes, walls and the hollow box's sides, also as compound
    // children) through Bullet's analytic sphere-box test, the exact closest point on the box,
    // instead of the default GJK iteration: GJK and its simplex solver were ~28% of a Transport
    // step (perf). Bullet leaves it off by default behind USE_BUGGY_SPHERE_BOX_ALGORITHM, a name
    // kept from an old version; today's code clamps the centre to the box (and resolves a centre
    // inside by the nearest face). The gold trajectory moved by at most 1.9e-4 (docs/envs.md).
    box_sphere.m_swapped = true;
    dispatcher.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE,
                                           &sphere_box);
    dispatcher.registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE,
                                           &box_sphere);
    if (pipeline == BulletPipeline::kPlanar) {
      // The hollow box's pairs (a compound against a convex body) through CompoundPairAlgorithm:
      // Bullet's compound algorithm with each transform and AABB formed once (its header; the
      // same trajectory bit for bit, which kStock, keeping Bullet's, checks in the tests).
      SMARL_CHECK(static_cast<int>(sizeof(CompoundPairAlgorithm)) <=
                      configuration.getCollisionAlgorithmPool()->getElementSize(),
                  "CompoundPairAlgorithm does not fit Bullet's collision algorithm pool");
      for (int convex = 0; convex < CONCAVE_SHAPES_START_HERE; ++convex) {
        dispatcher.registerCollisionCreateFunc(COMPOUND_SHAPE_PROXYTYPE, convex, &compound_other);
        dispatcher.registerCollisionCreateFunc(convex, COMPOUND_SHAPE_PROXYTYPE, &other_compound);
      }
    }
  }
  ~Impl() {
    if (!detached) {
      for (auto it = bodies.rbegin(); it != bodies.rend(); ++it)
        world->removeRigidBody(it->body.get());
    }
  }

  int add(std::vector<std::unique_ptr<btCollisionShape>> shapes, Motion motion,
          const BodyMaterial& m) {
    SMARL_CHECK(!detached, "add bodies before the first restart()");
    btCollisionShape* shape = shapes.back().get();
    const float mass = motion == Motion::kStatic ? 0.0f : m.mass;
    SMARL_CHECK(motion == Motion::kStatic || mass > 0.0f, "a moving body needs a positive mass");
    btVector3 inertia(0, 0, 0);
    if (mass > 0.0f) shape->calculateLocalInertia(mass, inertia);
    if (m.inertia > 0.0f) inertia.setZ(m.inertia);
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shape, inertia);
    info.m_linearDamping = m.linear_damping;
    info.m_angularDamping = m.angular_damping;
    info.m_friction = m.friction;
    info.m_restitution = m.restitution;
    info.m_additionalDamping = false;  // PlanarDynamicsWorld keeps the damping powers (its header)
    Body body;
    body.shapes = std::move(shapes);
    body.body = std::make_unique<btRigidBody>(info);
    body.motion = motion;
    btRigidBody& b = *body.body;
    if (motion != Motion::kStatic) b.setActivationState(DISABLE_DEACTIVATION);
    // Bodies turn about z only, a principal axis of every shape here, so the gyroscopic torque
    // w x Iw is zero: skip Bullet's implicit gyroscopic solve (on by default since 2.83).
    b.setFlags(b.getFlags() & ~BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY);
    b.setUserIndex(static_cast<int>(bodies.size()));
    switch (motion) {
      case Motion::kStatic:
        break;
      case Motion::kTranslating:
        b.setLinearFactor(btVector3(1, 1, 0));
        b.setAngularFactor(btVector3(0, 0, 0));
        break;
      case Motion::kFree:
        b.setLinearFactor(btVector3(1, 1, 0));
        b.setAngularFactor(btVector3(0, 0, 1));
        break;
      case Motion::kPinned:
        b.setLinearFactor(btVector3(0, 0, 0));
        b.setAngularFactor(btVector3(0, 0, 1));
        break;
    }
    world->addRigidBody(&b);
    bodies.push_back(std::move(body));
    return static_cast<int>(bodies.size()) - 1;
  }

  btRigidBody& body(int i) const {
    SMARL_CHECK(i >= 0 && i < static_cast<int>(bodies.size()), "body index " << i);
    return *bodies[i].body;
  }
};

PlanarWorld::PlanarWorld(BulletPipeline pipeline) {
  disable_bullet_profiler();
  arena_ = std::make_unique<WorldArena>();
  WorldArena::Scope scope(arena_.get());
  impl_ = std::make_unique<Impl>(pipeline);
  // The dispatcher's two tables of collision create functions (2 x 36 x 36 pointers, 20 kB of the
  // Impl), read only when a pair forms; its other members are its first and last bytes.
  const char* d = reinterpret_cast<const char*>(&impl_->dispatcher);
  arena_->skip_in_prefetch(d + 128, d + sizeof(btCollisionDispatcher) - 64);
}
PlanarWorld::~PlanarWorld() = default;

std::size_t PlanarWorld::memory_bytes() const { return arena_->bytes_used(); }

void PlanarWorld::prefetch(int part, int parts) const { arena_->prefetch(part, parts); }

int PlanarWorld::add_disc(float radius, Motion motion, const BodyMaterial& material) {
  WorldArena::Scope scope(arena_.get());
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  shapes.push_back(std::make_unique<btSphereShape>(radius));
  return impl_->add(std::move(shapes), motion, material);
}

int PlanarWorld::add_box(const Eigen::Vector2f& half_extents, Motion motion,
                         const BodyMaterial& material) {
  WorldArena::Scope scope(arena_.get());
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  shapes.push_back(box_shape(half_extents));
  return impl_->add(std::move(shapes), motion, material);
}

int PlanarWorld::add_hollow_box(const Eigen::Vector2f& inner_half, float thickness, Motion motion,
                                const BodyMaterial& material) {
  WorldArena::Scope scope(arena_.get());
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  auto compound = std::make_unique<btCompoundShape>(false);
  const float t = 0.5f * thickness;
  const float outer_y = inner_half.y() + thickness;
  // Right, left (full outer height), top, bottom (between them).
  const Eigen::Vector2f side_half(t, outer_y), cap_half(inner_half.x(), t);
  const Eigen::Vector2f centers[4] = {{inner_half.x() + t, 0},
                                      {-inner_half.x() - t, 0},
                                      {0, inner_half.y() + t},
                                      {0, -inner_half.y() - t}};
  for (int k = 0; k < 4; ++k) {
    shapes.push_back(box_shape(k < 2 ? side_half : cap_half));
    compound->addChildShape(planar_transform(centers[k], 0.0f), shapes.back().get());
  }
  shapes.push_back(std::move(compound));
  return impl_->add(std::move(shapes), motion, material);
}

void PlanarWorld::add_arena_walls(float half, float thickness) {
  const float t = 0.5f * thickness, outer = half + thickness;
  const Eigen::Vector2f side_half(t, outer), cap_half(half, t);
  const Eigen::Vector2f centers[4] = {{half + t, 0}, {-half - t, 0}, {0, half + t}, {0, -half - t}};
  for (int k = 0; k < 4; ++k) {
    const int body = add_box(k < 2 ? side_half : cap_half, Motion::kStatic, BodyMaterial{});
    BodyState s;
    s.position = centers[k];
    set_state(body, s);
  }
}

int PlanarWorld::num_bodies() const { return static_cast<int>(impl_->bodies.size()); }

int64_t PlanarWorld::normal_only_contact_rows() const {
  const auto* solver = impl_->frictionless_solver;
  return solver ? solver->normal_only_contacts() : 0;
}

int64_t PlanarWorld::solver_sweeps() const {
  const auto* solver = impl_->frictionless_solver;
  return solver ? solver->sweeps() : 0;
}

int64_t PlanarWorld::own_sweep_solves() const {
  const auto* solver = impl_->frictionless_solver;
  return solver ? solver->own_sweep_solves() : 0;
}

void PlanarWorld::set_solver_stopping(const SolverStopping& stopping) {
  SMARL_CHECK(stopping.iterations >= 1,
              "the contact solver needs at least 1 iteration, got " << stopping.iterations);
  SMARL_CHECK(stopping.residual_threshold >= 0.0f && std::isfinite(stopping.residual_threshold),
              "the contact solver's residual threshold must be finite and >= 0, got "
                  << stopping.residual_threshold);
  btContactSolverInfo& info = impl_->world->getSolverInfo();
  SMARL_CHECK(!impl_->bullet_defaults ||
                  (stopping.iterations == info.m_numIterations &&
                   stopping.residual_threshold == info.m_leastSquaresResidualThreshold),
              "BulletPipeline::kBulletDefaults keeps Bullet's solver stopping");
  info.m_numIterations = stopping.iterations;
  info.m_leastSquaresResidualThreshold = stopping.residual_threshold;
}

void PlanarWorld::restart() {
  WorldArena::Scope scope(arena_.get());
  Impl& w = *impl_;
  if (!w.detached) {
    for (auto it = w.bodies.rbegin(); it != w.bodies.rend(); ++it) {
      w.world->removeRigidBody(it->body.get());
    }
  }
  // With no proxy left this rebuilds the broadphase from scratch (tree, proxy ids, pair cache).
  w.broadphase.resetPool(&w.dispatcher);
  w.solver->reset();
  w.detached = true;
  w.last_dt = 0.0f;
}

void PlanarWorld::set_state(int body, const BodyState& s) {
  WorldArena::Scope scope(arena_.get());
  btRigidBody& b = impl_->body(body);
  const btTransform t = planar_transform(s.position, s.angle);
  b.setWorldTransform(t);
  b.setInterpolationWorldTransform(t);
  const btVector3 v(s.velocity.x(), s.velocity.y(), 0), w(0, 0, s.angular_velocity);
  b.setLinearVelocity(v);
  b.setAngularVelocity(w);
  b.setInterpolationLinearVelocity(v);
  b.setInterpolationAngularVelocity(w);
  b.clearForces();
  if (!impl_->detached) impl_->world->updateSingleAabb(&b);
}

BodyState PlanarWorld::state(int body) const {
  const btRigidBody& b = impl_->body(body);
  const btTransform& t = b.getWorldTransform();
  BodyState s;
  s.position = Eigen::Vector2f(t.getOrigin().x(), t.getOrigin().y());
  const btMatrix3x3& r = t.getBasis();
  s.angle = std::atan2(r[1][0], r[0][0]);
  s.velocity = Eigen::Vector2f(b.getLinearVelocity().x(), b.getLinearVelocity().y());
  s.angular_velocity = b.getAngularVelocity().z();
  return s;
}

void PlanarWorld::apply_force(int body, const Eigen::Vector2f& force) {
  impl_->body(body).applyCentralForce(btVector3(force.x(), force.y(), 0));
}

void PlanarWorld::set_max_angular_speed(int body, float max_speed) {
  impl_->body(body);
  impl_->bodies[body].max_angular_speed = max_speed;
}

void PlanarWorld::step_with_forces(const std::vector<int>& bodies, const float* u,
                                   float force_scale, float duration, int substeps) {
  const float dt = duration / static_cast<float>(substeps);
  for (int k = 0; k < substeps; ++k) {
    if (next_ != nullptr) next_->prefetch(k, substeps);
    for (size_t i = 0; i < bodies.size(); ++i) {
      apply_force(bodies[i], force_scale * Eigen::Vector2f(u[2 * i], u[2 * i + 1]));
    }
    step(dt);
  }
}

void PlanarWorld::step(float dt) {
  WorldArena::Scope scope(arena_.get());
  Impl& w = *impl_;
  if (w.detached) {
    for (auto& body : w.bodies) w.world->addRigidBody(body.body.get());
    w.detached = false;
  }
  w.world->stepSimulation(dt, 0);
  w.last_dt = dt;
  for (auto& body : w.bodies) {
    if (!std::isfinite(body.max_angular_speed)) continue;
    btRigidBody& b = *body.body;
    const float omega = b.getAngularVelocity().z();
    if (std::abs(omega) > body.max_angular_speed) {
      b.setAngularVelocity(btVector3(0, 0, std::copysign(body.max_angular_speed, omega)));
    }
  }
}

Eigen::Vector2f PlanarWorld::contact_force(int a, int b) const {
  const Impl& w = *impl_;
  Eigen::Vector2f force = Eigen::Vector2f::Zero();
  if (w.detached || w.last_dt <= 0.0f) return force;
  auto& dispatcher = const_cast<btCollisionDispatcher&>(w.dispatcher);
  const int count = dispatcher.getNumManifolds();
  for (int m = 0; m < count; ++m) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(m);
    const int i0 = manifold->getBody0()->getUserIndex(), i1 = manifold->getBody1()->getUserIndex();
    float sign;
    if (i0 == a && i1 == b) {
      sign = 1.0f;
    } else if (i0 == b && i1 == a) {
      sign = -1.0f;
    } else {
      continue;
    }
    // m_normalWorldOnB points from body 1 to body 0: a positive impulse pushes body 0 along it.
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      const btManifoldPoint& point = manifold->getContactPoint(c);
      const btVector3 impulse = point.m_normalWorldOnB * point.getAppliedImpulse();
      force += sign * Eigen::Vector2f(impulse.x(), impulse.y());
    }
  }
  return force / w.last_dt;
}

}  // namespace smarl::envs::contact
