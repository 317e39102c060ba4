// The planar Bullet pipeline (PlanarDynamicsWorld + FrictionlessContactSolver) against Bullet's own
// world and solver with the same world settings: the same scenes, the same forces, the same states
// and contact forces bit for bit; and against Bullet's default settings, within the solver's
// tolerance. The scenes are the three contact tasks' bodies (a turning box, a hollow box, a pinned
// bar, discs, arena walls) pushed into contact for hundreds of substeps, with a restart in between:
// without friction (normal rows only), with friction on every body (Bullet's rows only; it changes
// the trajectory), and with frictionless box and frictional discs (both kinds in one solve).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <vector>

#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>

#include "envs/contact/agent_bodies.h"
#include "envs/contact/compound_pair_algorithm.h"
#include "envs/contact/frictionless_contact_solver.h"
#include "envs/contact/planar_dynamics_world.h"
#include "envs/contact/planar_world.h"
#include "envs/contact/shape_aabb.h"

namespace smarl::envs::contact {
namespace {

using V2 = Eigen::Vector2f;

// Friction of the scene's big body (box, hollow box, bar) and of its discs.
struct Friction {
  float body = 0.0f;
  float discs = 0.0f;
};

struct Scene {
  std::function<void(PlanarWorld&, const Friction&)> build;
  std::function<void(PlanarWorld&)> start;
  std::vector<int> pushed;  // discs driven by the forces below
};

BodyMaterial material(float mass, float friction) {
  BodyMaterial m;
  m.mass = mass;
  m.linear_damping = 0.944f;
  m.friction = friction;
  return m;
}

// Transport: a free (turning) box of mass 5 and 4 discs around it in an arena.
Scene transport() {
  Scene s;
  s.build = [](PlanarWorld& w, const Friction& f) {
    w.add_box(V2(0.15f, 0.15f), Motion::kFree, material(5.0f, f.body));
    for (int i = 0; i < 4; ++i) w.add_disc(0.05f, Motion::kTranslating, material(1.0f, f.discs));
    w.add_arena_walls(1.0f, 0.1f);
  };
  s.start = [](PlanarWorld& w) {
    w.set_state(0, BodyState{V2(0.1f, -0.05f), 0.3f, V2::Zero(), 0.0f});
    const V2 at[4] = {{-0.2f, 0.0f}, {-0.15f, 0.2f}, {0.1f, -0.3f}, {0.4f, 0.1f}};
    for (int i = 0; i < 4; ++i) w.set_state(1 + i, BodyState{at[i], 0.0f, V2::Zero(), 0.0f});
  };
  s.pushed = {1, 2, 3, 4};
  return s;
}

// ReverseTransport: 3 discs inside a translating hollow box (a compound of 4 boxes).
Scene reverse_transport() {
  Scene s;
  s.build = [](PlanarWorld& w, const Friction& f) {
    w.add_hollow_box(V2(0.3f, 0.3f), 0.02f, Motion::kTranslating, material(10.0f, f.body));
    for (int i = 0; i < 3; ++i) w.add_disc(0.15f, Motion::kTranslating, material(1.0f, f.discs));
    w.add_arena_walls(1.2f, 0.1f);
  };
  s.start = [](PlanarWorld& w) {
    w.set_state(0, BodyState{V2(0.2f, 0.0f), 0.0f, V2::Zero(), 0.0f});
    const V2 at[3] = {{0.05f, 0.12f}, {0.18f, -0.1f}, {0.35f, 0.1f}};
    for (int i = 0; i < 3; ++i) w.set_state(1 + i, BodyState{at[i], 0.0f, V2::Zero(), 0.0f});
  };
  s.pushed = {1, 2, 3};
  return s;
}

// Wheel: a bar pinned at the origin (turning, speed-clamped) and 3 discs pushing it.
Scene wheel() {
  Scene s;
  s.build = [](PlanarWorld& w, const Friction& f) {
    BodyMaterial bar = material(15.0f, f.body);
    bar.linear_damping = 0.0f;
    bar.angular_damping = 0.14f;
    bar.inertia = 5.0f;
    w.set_max_angular_speed(w.add_box(V2(1.0f, 0.025f), Motion::kPinned, bar), 0.6f);
    for (int i = 0; i < 3; ++i) w.add_disc(0.05f, Motion::kTranslating, material(1.0f, f.discs));
  };
  s.start = [](PlanarWorld& w) {
    w.set_state(0, BodyState{V2::Zero(), 0.2f, V2::Zero(), 0.0f});
    const V2 at[3] = {{0.5f, 0.3f}, {-0.4f, -0.25f}, {0.8f, -0.2f}};
    for (int i = 0; i < 3; ++i) w.set_state(1 + i, BodyState{at[i], 0.0f, V2::Zero(), 0.0f});
  };
  s.pushed = {1, 2, 3};
  return s;
}

// Every body's state and every pair's contact force after each of `substeps` steps, twice from the
// same start with a restart in between (warm-start impulses and manifolds must not leak).
struct Trajectory {
  std::vector<float> states;          // per step and body: x, y, angle, vx, vy, omega
  std::vector<float> contact_forces;  // per step and ordered pair: fx, fy
  float max_contact_force = 0.0f;
  int64_t normal_only_rows = 0;
  int64_t solver_sweeps = 0;
  int64_t own_sweep_solves = 0;
};

Trajectory run(const Scene& scene, BulletPipeline pipeline, const Friction& friction, int substeps,
               const SolverStopping& stopping = {}) {
  PlanarWorld world(pipeline);
  scene.build(world, friction);
  world.set_solver_stopping(stopping);  // kBulletDefaults takes only Bullet's own (the default)
  Trajectory out;
  for (int episode = 0; episode < 2; ++episode) {
    world.restart();
    scene.start(world);
    for (int k = 0; k < substeps; ++k) {
      for (size_t i = 0; i < scene.pushed.size(); ++i) {
        const int b = scene.pushed[i];
        // Toward the origin (into the box, the bar, each other) with a turning sideways part.
        const V2 p = world.state(b).position;
        const float a = 0.05f * static_cast<float>(k) + 2.0f * static_cast<float>(i);
        world.apply_force(b, -1.5f * p + 0.6f * V2(std::cos(a), std::sin(a)));
      }
      world.step(0.02f);
      for (int b = 0; b < world.num_bodies(); ++b) {
        const BodyState s = world.state(b);
        out.states.insert(out.states.end(), {s.position.x(), s.position.y(), s.angle,
                                             s.velocity.x(), s.velocity.y(), s.angular_velocity});
        for (int c = 0; c < world.num_bodies(); ++c) {
          if (c == b) continue;
          const V2 f = world.contact_force(b, c);
          out.contact_forces.insert(out.contact_forces.end(), {f.x(), f.y()});
          out.max_contact_force = std::max(out.max_contact_force, f.norm());
        }
      }
    }
  }
  out.normal_only_rows = world.normal_only_contact_rows();
  out.solver_sweeps = world.solver_sweeps();
  out.own_sweep_solves = world.own_sweep_solves();
  return out;
}

uint32_t bits(float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

// The same floats bit for bit (a -0 against a +0 fails too).
void expect_bitwise_equal(const std::vector<float>& a, const std::vector<float>& b,
                          const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(bits(a[i]), bits(b[i])) << what << " value " << i << ": " << a[i] << " vs " << b[i];
  }
}

float largest_difference(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  float largest = 0.0f;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    largest = std::max(largest, std::abs(a[i] - b[i]));
  }
  return largest;
}

void expect_same_motion(const Trajectory& planar, const Trajectory& stock) {
  expect_bitwise_equal(planar.states, stock.states, "states");
  expect_bitwise_equal(planar.contact_forces, stock.contact_forces, "contact forces");
}

class PlanarPipeline : public ::testing::TestWithParam<int> {
 protected:
  Scene scene() const {
    switch (GetParam()) {
      case 0:
        return transport();
      case 1:
        return reverse_transport();
      default:
        return wheel();
    }
  }
  // The parameter's scene, 2 x 400 substeps.
  Trajectory run_scene(BulletPipeline pipeline, const Friction& friction,
                       const SolverStopping& stopping = {}) const {
    return run(scene(), pipeline, friction, 400, stopping);
  }
  // The parameter's scene through both pipelines.
  struct Both {
    Trajectory planar, stock;
  };
  Both run_both(const Friction& friction) const {
    return {run_scene(BulletPipeline::kPlanar, friction),
            run_scene(BulletPipeline::kStock, friction)};
  }
  // How far friction moved Bullet's own trajectory from the frictionless one.
  float friction_effect(const Trajectory& stock) const {
    return largest_difference(stock.states, run_scene(BulletPipeline::kStock, Friction{}).states);
  }
};

TEST_P(PlanarPipeline, StepsBitwiseLikeBulletsOwnWorldAndSolver) {
  const auto [planar, stock] = run_both(Friction{});
  EXPECT_GT(stock.max_contact_force, 0.1f);  // the scene has contacts to solve
  EXPECT_GT(planar.normal_only_rows, 400);   // ... and kPlanar solved them without friction rows
  EXPECT_EQ(stock.normal_only_rows, 0);
  EXPECT_GT(planar.own_sweep_solves, 100);  // ... and swept them with its own loop
  EXPECT_EQ(stock.own_sweep_solves, 0);
  expect_same_motion(planar, stock);
}

TEST_P(PlanarPipeline, WithFrictionTakesBulletsRowsAndStillMatches) {
  const Friction everywhere{0.5f, 0.5f};
  const auto [planar, stock] = run_both(everywhere);
  EXPECT_EQ(planar.normal_only_rows, 0);
  EXPECT_EQ(planar.own_sweep_solves, 0);  // friction rows: Bullet's sweeps
  expect_same_motion(planar, stock);
  EXPECT_GT(friction_effect(stock), 1e-3f);  // the rows were solved, not skipped
}

// A frictionless big body and frictional discs: disc-body pairs get normal rows only, disc-disc
// pairs Bullet's rows, in the same solve.
TEST_P(PlanarPipeline, MixedPairsInOneSolveStillMatch) {
  const Friction mixed{0.0f, 0.5f};
  const auto [planar, stock] = run_both(mixed);
  EXPECT_GT(planar.normal_only_rows, 0);
  // Solves with a disc-disc contact take Bullet's sweeps (friction rows), the others kPlanar's own.
  EXPECT_GT(planar.own_sweep_solves, 0);
  expect_same_motion(planar, stock);
  EXPECT_GT(friction_effect(stock), 1e-4f);  // the discs' rows acted (disc-disc contacts)
}

// PlanarWorld's settings (islands not split, static AABBs not recomputed each step) solve the same
// contacts as Bullet's default settings, in another order. Projected Gauss-Seidel stops after a
// fixed number of iterations, so the order shows in the trajectory at the solver's tolerance.
// Measured over 2 x 400 substeps (largest position / angle / velocity difference): Transport's
// bodies 1.1e-5 m / 3.7e-5 / 1.1e-4 m/s, Wheel's 1.9e-8 / 1.5e-8 / 9e-7, ReverseTransport's
// 2.5e-3 / 0 / 0.098: its three discs (radius 0.15) are pushed together inside a 0.6 x 0.6
// hollow box, jammed contacts where 10 iterations leave the impulses far from converged and the
// row order changes a disc's velocity in single substeps. Each scene is bounded by twice its own
// figure (a lost or doubled contact would let bodies pass through each other: centimetres), and
// each difference must be non-zero: the two settings did solve in another order.
struct ToleranceBounds {
  float position, angle, velocity;
};

TEST_P(PlanarPipeline, StaysWithinTheSolversToleranceOfBulletsDefaultSettings) {
  const Trajectory planar = run_scene(BulletPipeline::kPlanar, Friction{});
  const Trajectory defaults = run_scene(BulletPipeline::kBulletDefaults, Friction{});
  ASSERT_EQ(planar.states.size(), defaults.states.size());
  float position = 0.0f, velocity = 0.0f, angle = 0.0f;
  for (size_t i = 0; i < planar.states.size(); ++i) {
    const float d = std::abs(planar.states[i] - defaults.states[i]);
    switch (i % 6) {  // x, y, angle, vx, vy, omega
      case 0:
      case 1:
        position = std::max(position, d);
        break;
      case 2:
        angle = std::max(angle, d);
        break;
      default:
        velocity = std::max(velocity, d);
    }
  }
  std::printf("largest difference to Bullet's defaults: position %.3g, angle %.3g, velocity %.3g\n",
              position, angle, velocity);
  // Transport, ReverseTransport (its hollow box only translates: angle 0), Wheel.
  static const ToleranceBounds kBounds[] = {
      {2.2e-5f, 7.4e-5f, 2.2e-4f}, {5e-3f, 0.0f, 0.2f}, {4e-8f, 3e-8f, 2e-6f}};
  const ToleranceBounds& bound = kBounds[GetParam()];
  EXPECT_LT(position, bound.position);
  EXPECT_LE(angle, bound.angle);
  EXPECT_LT(velocity, bound.velocity);
  EXPECT_GT(position, 0.0f);
  EXPECT_GT(velocity, 0.0f);
  EXPECT_GT(defaults.max_contact_force, 0.1f);  // the scene has contacts to solve
}

// The contact envs' solver stopping (ContactPhysics: at most 10 sweeps, residual threshold 1e-10)
// against Bullet's (10 sweeps, threshold 0) and a converged solve (200 sweeps, threshold 0). Over
// 2 x 400 substeps, measured (largest state difference to the converged solve, Bullet's / the
// envs'; mean sweeps per substep, Bullet's / the envs'): Transport 1.3e-4 / 9.1e-5, 6.31 / 2.47;
// ReverseTransport 0.085 / 0.085, 9.76 / 6.33; Wheel 1.6e-6 / 4.1e-6, 4.55 / 2.05. Both errors are
// bounded by twice the measured figures, and the early stop's by 3x the full sweeps' plus 5e-6
// (Wheel's figures are micrometres): a threshold of 1e-8 fails both (Transport 4.3e-4, Wheel
// 1.5e-4). ReverseTransport's jammed discs are far from converged after 10 sweeps either way, so
// there the test checks the sweeps saved and the bitwise match more than the error.
TEST_P(PlanarPipeline, StopsEarlyAboutAsCloseToAConvergedSolveAsTenFullSweeps) {
  const SolverStopping envs = solver_stopping(ContactPhysics{});
  const Trajectory full = run_scene(BulletPipeline::kPlanar, Friction{});
  const Trajectory early = run_scene(BulletPipeline::kPlanar, Friction{}, envs);
  const Trajectory converged = run_scene(BulletPipeline::kPlanar, Friction{}, {200, 0.0f});
  const float full_error = largest_difference(full.states, converged.states);
  const float early_error = largest_difference(early.states, converged.states);
  const double substeps = 2 * 400;
  std::printf(
      "to the converged solve: full sweeps %.3g, early stop %.3g; sweeps per substep: "
      "full %.2f, early %.2f, converged %.2f\n",
      full_error, early_error, full.solver_sweeps / substeps, early.solver_sweeps / substeps,
      converged.solver_sweeps / substeps);
  // Transport, ReverseTransport, Wheel.
  static const float kEarlyBound[] = {1.8e-4f, 0.17f, 8.2e-6f};
  EXPECT_LT(early_error, kEarlyBound[GetParam()]);
  EXPECT_LT(full_error, kEarlyBound[GetParam()]);
  EXPECT_LT(early_error, 3.0f * full_error + 5e-6f);
  EXPECT_LT(early.solver_sweeps, 0.75 * full.solver_sweeps);
  EXPECT_GT(converged.solver_sweeps / substeps, 20.0);  // the 200-sweep limit took effect
  // The early stop is Bullet's test (in kPlanar's own sweep loop), so kPlanar and kStock still
  // step alike bit for bit.
  expect_same_motion(early, run_scene(BulletPipeline::kStock, Friction{}, envs));
}

// shape_aabb gives Bullet's own getAabb bits for spheres and boxes, turned and moved, and declines
// other shapes.
TEST(ShapeAabb, MatchesBulletsGetAabbBitForBit) {
  btSphereShape sphere(0.0537f);
  btBoxShape box(btVector3(0.31f, 0.0123f, 0.1f));
  box.setMargin(0.0071f);
  btCompoundShape compound;
  btTransform t(btQuaternion(btVector3(0, 0, 1), 0.7311f), btVector3(0.123f, -0.456f, 0.0f));
  for (const btCollisionShape* shape :
       {static_cast<btCollisionShape*>(&sphere), static_cast<btCollisionShape*>(&box)}) {
    btVector3 bullet_min, bullet_max, min, max;
    shape->getAabb(t, bullet_min, bullet_max);
    ASSERT_TRUE(shape_aabb(*shape, t, min, max));
    EXPECT_EQ(std::memcmp(&min[0], &bullet_min[0], 3 * sizeof(btScalar)), 0) << shape->getName();
    EXPECT_EQ(std::memcmp(&max[0], &bullet_max[0], 3 * sizeof(btScalar)), 0) << shape->getName();
  }
  // The box turned by 0.7311 rad is wider than its half extents (0.31 + 0.0071 margin) along x.
  btVector3 min, max;
  ASSERT_TRUE(shape_aabb(box, t, min, max));
  EXPECT_GT(max.x() - 0.123f, 0.3171f * std::cos(0.7311f));
  EXPECT_LT(max.x() - 0.123f, 0.3171f);
  EXPECT_FALSE(shape_aabb(compound, t, min, max));
}

// PlanarDynamicsWorld::updateAabbs hands the broadphase the bits Bullet's updateAabbs does, for
// moving spheres and turned boxes (its inline AABBs, the swept union with the predicted transform),
// a compound (Bullet's own path) and a static box.
TEST(PlanarDynamicsWorld, UpdatesAabbsBitwiseLikeBullet) {
  btSphereShape sphere(0.05f), sphere2(0.04f);
  btBoxShape box(btVector3(0.2f, 0.03f, 0.1f));
  btCompoundShape compound;
  compound.addChildShape(btTransform(btQuaternion::getIdentity(), btVector3(0.1f, 0, 0)), &box);
  auto aabbs = [&](bool planar) {
    btDefaultCollisionConfiguration configuration;
    btCollisionDispatcher dispatcher(&configuration);
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    std::unique_ptr<btDiscreteDynamicsWorld> world;
    if (planar) {
      world =
          std::make_unique<PlanarDynamicsWorld>(&dispatcher, &broadphase, &solver, &configuration);
    } else {
      world = std::make_unique<btDiscreteDynamicsWorld>(&dispatcher, &broadphase, &solver,
                                                        &configuration);
    }
    const btCollisionShape* shapes[] = {&sphere, &box, &compound, &sphere2, &box};
    std::vector<std::unique_ptr<btRigidBody>> bodies;
    for (int i = 0; i < 5; ++i) {
      const btScalar mass = i == 4 ? 0 : 1;  // the last box static
      btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr,
                                                    const_cast<btCollisionShape*>(shapes[i]));
      bodies.push_back(std::make_unique<btRigidBody>(info));
      btRigidBody& b = *bodies.back();
      b.setWorldTransform(btTransform(btQuaternion(btVector3(0, 0, 1), 0.3f * i + 0.123f),
                                      btVector3(0.37f * i - 0.6f, 0.11f * i, 0)));
      // A predicted transform elsewhere: the AABB is the union of both.
      b.setInterpolationWorldTransform(btTransform(btQuaternion(btVector3(0, 0, 1), 0.2f * i),
                                                   btVector3(0.37f * i - 0.55f, 0.1f * i, 0)));
      world->addRigidBody(&b);
    }
    world->setForceUpdateAllAabbs(true);  // the static box too
    world->updateAabbs();
    std::vector<btVector3> out;
    for (auto& b : bodies) {
      out.push_back(b->getBroadphaseHandle()->m_aabbMin);
      out.push_back(b->getBroadphaseHandle()->m_aabbMax);
    }
    for (auto& b : bodies) world->removeRigidBody(b.get());
    return out;
  };
  const std::vector<btVector3> planar = aabbs(true), bullet = aabbs(false);
  ASSERT_EQ(planar.size(), bullet.size());
  for (size_t i = 0; i < planar.size(); ++i) {
    EXPECT_EQ(std::memcmp(&planar[i][0], &bullet[i][0], 3 * sizeof(btScalar)), 0) << i;
  }
  // The swept union is wider than the sphere's own AABB at its world transform (0.05 + 0.02).
  EXPECT_GT(planar[1].x() - planar[0].x(), 2 * 0.07f + 0.04f);
}

// Settings the solver cannot take are refused; kBulletDefaults keeps Bullet's.
TEST(PlanarWorld, RefusesSolverStoppingItCannotTake) {
  PlanarWorld world;
  EXPECT_THROW(world.set_solver_stopping({0, 0.0f}), std::exception);
  EXPECT_THROW(world.set_solver_stopping({10, -1.0f}), std::exception);
  EXPECT_THROW(world.set_solver_stopping({10, std::nanf("")}), std::exception);
  world.set_solver_stopping({3, 1e-6f});
  PlanarWorld defaults(BulletPipeline::kBulletDefaults);
  defaults.set_solver_stopping({});  // Bullet's own
  EXPECT_THROW(defaults.set_solver_stopping({10, 1e-10f}), std::exception);
}

std::string scene_name(const ::testing::TestParamInfo<int>& info) {
  static const char* const kNames[] = {"Transport", "ReverseTransport", "Wheel"};
  return kNames[info.param];
}
INSTANTIATE_TEST_SUITE_P(ContactTaskBodies, PlanarPipeline, ::testing::Values(0, 1, 2), scene_name);

// CompoundPairAlgorithm (kPlanar) against Bullet's compound algorithm (kStock) beyond the task
// scenes: a hollow box that turns (rotated children) in a small arena, knocked into the walls
// (compound against static boxes) by discs inside and outside it (compound against spheres),
// so that child algorithms are made and dropped as children come into and out of overlap. Bullet
// orders a pair by creation, so with the outside disc made before the box that disc's pair has
// the compound second (Bullet's swapped case).
void expect_compound_pairs_like_bullets(bool disc_first) {
  const int box = disc_first ? 1 : 0, outside = disc_first ? 0 : 3;
  const int inside[2] = {disc_first ? 2 : 1, disc_first ? 3 : 2};
  Scene s;
  s.build = [=](PlanarWorld& w, const Friction&) {
    const auto disc = [&w](float radius) {
      w.add_disc(radius, Motion::kTranslating, material(1.0f, 0.0f));
    };
    if (disc_first) disc(0.06f);
    w.add_hollow_box(V2(0.25f, 0.2f), 0.03f, Motion::kFree, material(4.0f, 0.0f));
    disc(0.08f);
    disc(0.08f);
    if (!disc_first) disc(0.06f);
    w.add_arena_walls(0.5f, 0.1f);
  };
  s.start = [=](PlanarWorld& w) {
    w.set_state(box, BodyState{V2(0.1f, 0.05f), 0.3f, V2(0.8f, 0.3f), 1.5f});
    w.set_state(inside[0], BodyState{V2(0.05f, 0.0f), 0.0f, V2(1.0f, 0.5f), 0.0f});
    w.set_state(inside[1], BodyState{V2(0.2f, 0.1f), 0.0f, V2(-0.5f, 1.0f), 0.0f});
    w.set_state(outside, BodyState{V2(-0.4f, -0.4f), 0.0f, V2(0.3f, 0.0f), 0.0f});
  };
  s.pushed = {inside[0], inside[1], outside};
  const CompoundPairAlgorithm::Calls before = CompoundPairAlgorithm::calls_on_this_thread();
  const Trajectory planar = run(s, BulletPipeline::kPlanar, Friction{}, 400);
  const CompoundPairAlgorithm::Calls after = CompoundPairAlgorithm::calls_on_this_thread();
  const Trajectory stock = run(s, BulletPipeline::kStock, Friction{}, 400);
  EXPECT_EQ(CompoundPairAlgorithm::calls_on_this_thread().own_path, after.own_path);  // kStock
  // 3 discs and the walls the box's AABB reaches, at every one of 800 substeps.
  const int64_t own = after.own_path - before.own_path;
  EXPECT_GT(own, 3 * 800);
  // The box is the only compound: at each substep its first pair forms the children's frames and
  // every later pair of that pass takes them.
  EXPECT_EQ(after.child_frames_reused - before.child_frames_reused, own - 800);
  // The outside disc's pair (at the substeps where its AABB overlaps the box's: 764 of 800) when
  // it was made first; never otherwise.
  if (disc_first) {
    EXPECT_GT(after.compound_second - before.compound_second, 400);
  } else {
    EXPECT_EQ(after.compound_second, before.compound_second);
  }
  expect_same_motion(planar, stock);

  // The scene did what it is for: the box turned, and walls and discs pushed on it.
  const int bodies = 8;  // box, 3 discs, 4 walls
  float turned = 0.0f, wall_force = 0.0f, disc_force = 0.0f;
  for (size_t step = 0; step < stock.states.size() / (6 * bodies); ++step) {
    turned = std::max(turned, std::abs(stock.states[(step * bodies + box) * 6 + 2] - 0.3f));
    for (int other = 0; other < bodies; ++other) {
      if (other == box) continue;
      // Per step, per body b, the pairs (b, c) for every c != b in order, 2 floats each.
      const size_t at = (step * bodies + box) * (bodies - 1) * 2 + 2 * (other - (other > box));
      const float f = std::hypot(stock.contact_forces[at], stock.contact_forces[at + 1]);
      float& largest = other < 4 ? disc_force : wall_force;
      largest = std::max(largest, f);
    }
  }
  EXPECT_GT(turned, 0.1f);
  EXPECT_GT(wall_force, 0.1f);
  EXPECT_GT(disc_force, 0.1f);
}

TEST(CompoundPairAlgorithm, StepsBitwiseLikeBulletsCompoundAlgorithm) {
  expect_compound_pairs_like_bullets(/*disc_first=*/false);
}

TEST(CompoundPairAlgorithm, StepsBitwiseLikeBulletsWithTheCompoundSecondInAPair) {
  expect_compound_pairs_like_bullets(/*disc_first=*/true);
}

// Frames are shared only within one CollisionPass: a bare collision world (no PlanarDynamicsWorld)
// with a two-child compound and two spheres touching it, so two compound pairs per detection.
TEST(CompoundPairAlgorithm, SharesChildFramesOnlyWithinOnePass) {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher(&configuration);
  CompoundPairAlgorithm::CreateFunc compound_other{false}, other_compound{true};
  dispatcher.registerCollisionCreateFunc(COMPOUND_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE,
                                         &compound_other);
  dispatcher.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, COMPOUND_SHAPE_PROXYTYPE,
                                         &other_compound);
  btDbvtBroadphase broadphase;
  btCollisionWorld world(&dispatcher, &broadphase, &configuration);
  btBoxShape side(btVector3(0.05f, 0.3f, 0.1f));
  btCompoundShape compound(false);
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(-0.3f, 0, 0));
  compound.addChildShape(t, &side);
  t.setOrigin(btVector3(0.3f, 0, 0));
  compound.addChildShape(t, &side);
  btSphereShape ball(0.1f);
  btCollisionObject box, left, right;
  box.setCollisionShape(&compound);
  left.setCollisionShape(&ball);
  right.setCollisionShape(&ball);
  t.setOrigin(btVector3(-0.2f, 0, 0));  // 0.05 into the left side
  left.setWorldTransform(t);
  t.setOrigin(btVector3(0.2f, 0, 0));
  right.setWorldTransform(t);
  world.addCollisionObject(&box);
  world.addCollisionObject(&left);
  world.addCollisionObject(&right);

  const auto detect = [&] {
    const auto before = CompoundPairAlgorithm::calls_on_this_thread();
    world.performDiscreteCollisionDetection();
    const auto after = CompoundPairAlgorithm::calls_on_this_thread();
    EXPECT_EQ(after.own_path - before.own_path, 2);  // both spheres' pairs took the own path
    return after.child_frames_reused - before.child_frames_reused;
  };
  EXPECT_EQ(detect(), 0);  // no pass open: each pair forms its own
  {
    const CompoundPairAlgorithm::CollisionPass pass;
    EXPECT_EQ(detect(), 1);  // the second pair takes the first one's
  }
  {
    const CompoundPairAlgorithm::CollisionPass pass;
    EXPECT_EQ(detect(), 1);  // nothing carried over from the last pass
    // The box moved within the pass: its first pair forms the frames anew (the second takes
    // those), and the contacts follow the box, 0.02 deeper on the left and shallower on the right.
    t.setOrigin(btVector3(0.02f, 0, 0));
    box.setWorldTransform(t);
    EXPECT_EQ(detect(), 1);
    std::vector<float> depths;
    for (int m = 0; m < dispatcher.getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(m);
      for (int c = 0; c < manifold->getNumContacts(); ++c) {
        depths.push_back(manifold->getContactPoint(c).getDistance());
      }
    }
    std::sort(depths.begin(), depths.end());
    ASSERT_EQ(depths.size(), 2u);
    EXPECT_NEAR(depths[0], -0.07f, 1e-5f);
    EXPECT_NEAR(depths[1], -0.03f, 1e-5f);
    // Back where it was: both pairs take the frames formed for that transform earlier in the
    // pass (the same values), and the contacts are those of the start again.
    t.setOrigin(btVector3(0, 0, 0));
    box.setWorldTransform(t);
    EXPECT_EQ(detect(), 2);
  }
  // Each sphere touches one side, 0.05 deep: one contact per sphere, in that side's manifold.
  int contacts = 0;
  for (int m = 0; m < dispatcher.getNumManifolds(); ++m) {
    const btPersistentManifold* manifold = dispatcher.getManifoldByIndexInternal(m);
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      EXPECT_NEAR(manifold->getContactPoint(c).getDistance(), -0.05f, 1e-5f);
      ++contacts;
    }
  }
  EXPECT_EQ(contacts, 2);
  world.removeCollisionObject(&right);
  world.removeCollisionObject(&left);
  world.removeCollisionObject(&box);
}

// The solver on its own: a disc pushed into a static box, each contact point one normal row and
// no friction row while the pair has no friction; with friction on the disc, the stock rows.
long long normal_only_rows(float disc_friction) {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher(&configuration);
  btSphereBoxCollisionAlgorithm::CreateFunc sphere_box, box_sphere;
  box_sphere.m_swapped = true;
  dispatcher.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE, &sphere_box);
  dispatcher.registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE, &box_sphere);
  btDbvtBroadphase broadphase;
  FrictionlessContactSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &configuration);
  world.setGravity(btVector3(0, 0, 0));
  btBoxShape box_shape(btVector3(0.1f, 0.1f, 0.1f));
  btSphereShape disc_shape(0.05f);
  btRigidBody box(0.0f, nullptr, &box_shape);
  btVector3 inertia;
  disc_shape.calculateLocalInertia(1.0f, inertia);
  btRigidBody disc(1.0f, nullptr, &disc_shape, inertia);
  box.setFriction(0.7f);  // the disc's friction decides: the combined value is the product
  disc.setFriction(disc_friction);
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(0.15f, 0, 0));  // touching the +x face
  disc.setWorldTransform(t);
  disc.setActivationState(DISABLE_DEACTIVATION);
  world.addRigidBody(&box);
  world.addRigidBody(&disc);
  for (int k = 0; k < 20; ++k) {
    disc.applyCentralForce(btVector3(-1, 0, 0));
    world.stepSimulation(0.02f, 0);
  }
  EXPECT_LT(disc.getWorldTransform().getOrigin().x(), 0.15f + 1e-3f);  // held by the box
  EXPECT_GT(disc.getWorldTransform().getOrigin().x(), 0.14f);
  world.removeRigidBody(&disc);
  world.removeRigidBody(&box);
  return solver.normal_only_contacts();
}

TEST(FrictionlessContactSolver, WritesOnlyNormalRowsForFrictionlessPairs) {
  const long long frictionless = normal_only_rows(0.0f);
  EXPECT_GE(frictionless, 19);  // one contact point per substep once touching (20 substeps)
  EXPECT_LE(frictionless, 20);
  EXPECT_EQ(normal_only_rows(0.3f), 0);
}

// Bullet's random row order shuffles the friction rows with the generator that also orders the
// normal rows, so leaving rows out would change the order: with it, the solver keeps Bullet's rows.
struct RandomOrderRun {
  std::vector<float> positions;
  int64_t normal_only = 0;
};

RandomOrderRun random_order_run(bool frictionless_solver) {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher(&configuration);
  btDbvtBroadphase broadphase;
  FrictionlessContactSolver frictionless;
  btSequentialImpulseConstraintSolver stock;
  btConstraintSolver* solver = frictionless_solver ? static_cast<btConstraintSolver*>(&frictionless)
                                                   : static_cast<btConstraintSolver*>(&stock);
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, solver, &configuration);
  world.setGravity(btVector3(0, 0, 0));
  world.getSolverInfo().m_solverMode |= SOLVER_RANDMIZE_ORDER;
  btBoxShape box_shape(btVector3(0.1f, 0.1f, 0.1f));
  btSphereShape disc_shape(0.05f);
  btRigidBody box(0.0f, nullptr, &box_shape);
  box.setFriction(0.0f);
  btVector3 inertia;
  disc_shape.calculateLocalInertia(1.0f, inertia);
  std::vector<std::unique_ptr<btRigidBody>> discs;
  world.addRigidBody(&box);
  for (int i = 0; i < 4; ++i) {
    discs.push_back(std::make_unique<btRigidBody>(1.0f, nullptr, &disc_shape, inertia));
    btRigidBody& d = *discs.back();
    btTransform t;
    t.setIdentity();
    t.setOrigin(btVector3(0.15f, -0.09f + 0.06f * static_cast<float>(i), 0));  // touching, in a row
    d.setWorldTransform(t);
    d.setFriction(0.0f);
    d.setActivationState(DISABLE_DEACTIVATION);
    world.addRigidBody(&d);
  }
  RandomOrderRun out;
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 4; ++i) {
      discs[i]->applyCentralForce(btVector3(-1.0f, 0.3f * static_cast<float>(i - 1), 0));
    }
    world.stepSimulation(0.02f, 0);
    for (const auto& d : discs) {
      const btVector3& p = d->getWorldTransform().getOrigin();
      out.positions.insert(out.positions.end(), {p.x(), p.y(), p.z()});
    }
  }
  for (auto it = discs.rbegin(); it != discs.rend(); ++it) world.removeRigidBody(it->get());
  world.removeRigidBody(&box);
  out.normal_only = frictionless.normal_only_contacts();
  return out;
}

TEST(FrictionlessContactSolver, KeepsBulletsRowsUnderRandomRowOrder) {
  const RandomOrderRun mine = random_order_run(true);
  const RandomOrderRun bullet = random_order_run(false);
  EXPECT_EQ(mine.normal_only, 0);
  expect_bitwise_equal(mine.positions, bullet.positions, "disc positions");
}

}  // namespace
}  // namespace smarl::envs::contact
