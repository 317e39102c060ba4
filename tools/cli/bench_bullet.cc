// smarl bench bullet: the physical limit of the Bullet contact envs. A bare btDiscreteDynamicsWorld
// with the bodies of Transport (a 0.3 x 0.3 box of mass 5, N discs of radius 0.05 and mass 1, four
// static arena walls at +-1), the discs touching the box's faces and pushed into it with a
// constant force, stepped with stepSimulation(0.02, 0) — Transport's substep. Nothing else: no
// env, no reward, no graph, no thread pool. `smarl bench env --env Transport --episodes K` reports
// the env's microseconds per Bullet substep per env in the same unit.
//
// Two cases: Bullet's default collision configuration (sphere-box pairs through GJK), and with its
// analytic sphere-box algorithm registered, as the contact envs' PlanarWorld does.
#include <array>
#include <iostream>
#include <memory>
#include <vector>

#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>

#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct BulletBenchOptions {
  std::vector<int> agents = {4};
  double min_time_s = 0.5;
};

constexpr float kSubstep = 0.02f;
constexpr float kBoxHalf = 0.15f, kDiscRadius = 0.05f, kArenaHalf = 1.0f, kWallHalf = 0.05f;

class BareWorld {
 public:
  BareWorld(int num_discs, bool analytic_sphere_box) {
    world_.setGravity(btVector3(0, 0, 0));
    if (analytic_sphere_box) {
      box_sphere_.m_swapped = true;
      dispatcher_.registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE,
                                              &sphere_box_);
      dispatcher_.registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE,
                                              &box_sphere_);
    }
    // Box in the middle, free in the plane.
    add(std::make_unique<btBoxShape>(btVector3(kBoxHalf, kBoxHalf, 0.1f)), 5.0f, {0, 0}, true);
    // Discs around it, on its faces, each pushed toward the centre.
    for (int i = 0; i < num_discs; ++i) {
      const float angle = 2.0f * static_cast<float>(M_PI) * i / num_discs;
      const btVector3 dir(std::cos(angle), std::sin(angle), 0);
      const float reach = kBoxHalf / std::max(std::abs(dir.x()), std::abs(dir.y())) + kDiscRadius;
      btRigidBody* disc = add(std::make_unique<btSphereShape>(kDiscRadius), 1.0f,
                              {reach * dir.x(), reach * dir.y()}, false);
      pushed_.push_back({disc, -0.5f * dir});
    }
    // Arena walls.
    const float outer = kArenaHalf + 2.0f * kWallHalf;
    const std::array<std::array<float, 4>, 4> walls = {
        {{kArenaHalf + kWallHalf, 0, kWallHalf, outer},
         {-kArenaHalf - kWallHalf, 0, kWallHalf, outer},
         {0, kArenaHalf + kWallHalf, kArenaHalf, kWallHalf},
         {0, -kArenaHalf - kWallHalf, kArenaHalf, kWallHalf}}};
    for (const auto& w : walls) {
      add(std::make_unique<btBoxShape>(btVector3(w[2], w[3], 0.1f)), 0.0f, {w[0], w[1]}, false);
    }
  }
  ~BareWorld() {
    for (auto it = bodies_.rbegin(); it != bodies_.rend(); ++it) world_.removeRigidBody(it->get());
  }

  void substep() {
    for (const auto& [body, force] : pushed_) body->applyCentralForce(force);
    world_.stepSimulation(kSubstep, 0);
  }

 private:
  btRigidBody* add(std::unique_ptr<btCollisionShape> shape, float mass, std::array<float, 2> at,
                   bool turns) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0.0f) shape->calculateLocalInertia(mass, inertia);
    btTransform t;
    t.setIdentity();
    t.setOrigin(btVector3(at[0], at[1], 0));
    auto state = std::make_unique<btDefaultMotionState>(t);
    auto body = std::make_unique<btRigidBody>(
        btRigidBody::btRigidBodyConstructionInfo(mass, state.get(), shape.get(), inertia));
    if (mass > 0.0f) {
      body->setActivationState(DISABLE_DEACTIVATION);
      body->setLinearFactor(btVector3(1, 1, 0));
      body->setAngularFactor(turns ? btVector3(0, 0, 1) : btVector3(0, 0, 0));
    }
    world_.addRigidBody(body.get());
    shapes_.push_back(std::move(shape));
    states_.push_back(std::move(state));
    bodies_.push_back(std::move(body));
    return bodies_.back().get();
  }

  btDefaultCollisionConfiguration configuration_;
  btSphereBoxCollisionAlgorithm::CreateFunc sphere_box_, box_sphere_;
  btCollisionDispatcher dispatcher_{&configuration_};
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_{&dispatcher_, &broadphase_, &solver_, &configuration_};
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btMotionState>> states_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::vector<std::pair<btRigidBody*, btVector3>> pushed_;
};
}  // namespace

Command add_bench_bullet(CLI::App& bench) {
  auto options = std::make_shared<BulletBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "bullet", "Microseconds per substep of a bare Bullet world with Transport's bodies");
  app->add_option("--agents", options->agents, "Disc counts N")
      ->delimiter(',')
      ->check(CLI::Range(1, 64));
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  return {app, [options](Registries&) {
            nlohmann::json rows = nlohmann::json::array();
            for (int n : options->agents) {
              for (bool analytic : {false, true}) {
                BareWorld world(n, analytic);
                for (int k = 0; k < 50; ++k) world.substep();  // contacts established
                const std::string pairs = analytic ? "analytic" : "gjk";
                std::vector<bench::BenchCase> cases = {
                    {"bullet/N=" + std::to_string(n) + "/sphere_box=" + pairs,
                     [&](benchmark::State& state) {
                       for (auto _ : state) world.substep();
                     },
                     {{"N", n}, {"sphere_box", pairs}}}};
                auto row =
                    bench::run_bench_cases(cases, bench::BenchOptions{options->min_time_s}).at(0);
                row["us_per_substep"] = row["real_time_s"].get<double>() * 1e6;
                rows.push_back(row);
              }
            }
            std::cout << nlohmann::json{{"benchmark", "bullet"}, {"results", rows}}.dump(2) << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
