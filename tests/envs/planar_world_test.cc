// The planar Bullet pipeline (PlanarDynamicsWorld + FrictionlessContactSolver) against Bullet's own
// world and solver: the same scenes, the same forces, the same states bit for bit. The scenes are
// the three contact tasks' bodies (a turning box, a hollow box, a pinned bar, discs, arena walls)
// pushed into contact for hundreds of substeps, with a restart in between; the same with friction
// on every body takes the solver's stock rows and must match too (and differ from frictionless).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>

#include "envs/contact/frictionless_contact_solver.h"
#include "envs/contact/planar_world.h"

namespace smarl::envs::contact {
namespace {

using V2 = Eigen::Vector2f;

struct Scene {
  std::function<void(PlanarWorld&, float friction)> build;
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
  s.build = [](PlanarWorld& w, float f) {
    w.add_box(V2(0.15f, 0.15f), Motion::kFree, material(5.0f, f));
    for (int i = 0; i < 4; ++i) w.add_disc(0.05f, Motion::kTranslating, material(1.0f, f));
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
  s.build = [](PlanarWorld& w, float f) {
    w.add_hollow_box(V2(0.3f, 0.3f), 0.02f, Motion::kTranslating, material(10.0f, f));
    for (int i = 0; i < 3; ++i) w.add_disc(0.15f, Motion::kTranslating, material(1.0f, f));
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
  s.build = [](PlanarWorld& w, float f) {
    BodyMaterial bar = material(15.0f, f);
    bar.linear_damping = 0.0f;
    bar.angular_damping = 0.14f;
    bar.inertia = 5.0f;
    w.set_max_angular_speed(w.add_box(V2(1.0f, 0.025f), Motion::kPinned, bar), 0.6f);
    for (int i = 0; i < 3; ++i) w.add_disc(0.05f, Motion::kTranslating, material(1.0f, f));
  };
  s.start = [](PlanarWorld& w) {
    w.set_state(0, BodyState{V2::Zero(), 0.2f, V2::Zero(), 0.0f});
    const V2 at[3] = {{0.5f, 0.3f}, {-0.4f, -0.25f}, {0.8f, -0.2f}};
    for (int i = 0; i < 3; ++i) w.set_state(1 + i, BodyState{at[i], 0.0f, V2::Zero(), 0.0f});
  };
  s.pushed = {1, 2, 3};
  return s;
}

// Every body's state after each of `substeps` steps, twice from the same start with a restart in
// between (warm-start impulses and manifolds must not leak), and the largest contact force seen.
struct Trajectory {
  std::vector<float> states;
  float max_contact_force = 0.0f;
};

Trajectory run(const Scene& scene, BulletPipeline pipeline, float friction, int substeps) {
  PlanarWorld world(pipeline);
  scene.build(world, friction);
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
          if (c != b) {
            out.max_contact_force =
                std::max(out.max_contact_force, world.contact_force(b, c).norm());
          }
        }
      }
    }
  }
  return out;
}

void expect_bitwise_equal(const std::vector<float>& a, const std::vector<float>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i], b[i]) << "value " << i << " (body state " << i / 6 << ")";
  }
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
};

TEST_P(PlanarPipeline, StepsBitwiseLikeBulletsOwnWorldAndSolver) {
  const Trajectory planar = run(scene(), BulletPipeline::kPlanar, 0.0f, 400);
  const Trajectory stock = run(scene(), BulletPipeline::kStock, 0.0f, 400);
  EXPECT_GT(stock.max_contact_force, 0.1f);  // the scene has contacts to solve
  expect_bitwise_equal(planar.states, stock.states);
}

TEST_P(PlanarPipeline, WithFrictionTakesTheStockRowsAndStillMatches) {
  const Trajectory planar = run(scene(), BulletPipeline::kPlanar, 0.5f, 400);
  const Trajectory stock = run(scene(), BulletPipeline::kStock, 0.5f, 400);
  expect_bitwise_equal(planar.states, stock.states);
  // Friction changes the trajectory: the rows were solved, not skipped.
  const Trajectory frictionless = run(scene(), BulletPipeline::kStock, 0.0f, 400);
  ASSERT_EQ(frictionless.states.size(), stock.states.size());
  float largest = 0.0f;
  for (size_t i = 0; i < stock.states.size(); ++i) {
    largest = std::max(largest, std::abs(stock.states[i] - frictionless.states[i]));
  }
  EXPECT_GT(largest, 1e-3f);
}

std::string scene_name(const ::testing::TestParamInfo<int>& info) {
  static const char* const kNames[] = {"Transport", "ReverseTransport", "Wheel"};
  return kNames[info.param];
}
INSTANTIATE_TEST_SUITE_P(ContactTaskBodies, PlanarPipeline, ::testing::Values(0, 1, 2), scene_name);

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

}  // namespace
}  // namespace smarl::envs::contact
