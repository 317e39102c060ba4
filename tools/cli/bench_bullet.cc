// smarl bench bullet: the physical limit of the Bullet contact envs. A bare world with the bodies
// of Transport (a 0.3 x 0.3 box of mass 5, N discs of radius 0.05 and mass 1, four static arena
// walls at +-1, Transport's damping, no friction), the discs touching the box's faces and pushed
// into it with a constant force, stepped at 0.02 s — Transport's substep. Nothing else: no env, no
// reward, no graph, no thread pool. `smarl bench env --env Transport --episodes K` reports the
// env's microseconds per Bullet substep per env in the same unit.
//
// Five cases: a bare Bullet world ("bare": btDiscreteDynamicsWorld and its solver, Bullet's
// defaults, pipeline "stock") with its default collision configuration (sphere-box pairs through
// GJK) and with its analytic sphere-box algorithm registered; the contact envs' PlanarWorld
// (analytic pairs, its objects in its own arena, box margin 0.001, no gyroscopic solve;
// envs/contact/planar_world.h) through Bullet's own world and solver with Bullet's default world
// settings ("bullet_defaults") and with PlanarWorld's (islands not split, static AABBs not
// recomputed each step, the envs' solver stopping: "stock"), and through PlanarDynamicsWorld and
// FrictionlessContactSolver
// ("planar", what the envs use). The last two step the same trajectory bit for bit.
//
// --worlds W steps W copies of a world in turn, --substeps S (20: an env step of Transport) each,
// as a vec env of W envs steps its worlds: the per-substep cost over all W x S substeps then
// includes what a world costs when W - 1 others have run since its last turn. --world picks the
// kinds timed (bare and PlanarWorld; the bare world's default pools take ~4 MB per copy).
#include <algorithm>
#include <array>
#include <iostream>
#include <memory>
#include <vector>

#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>

#include "envs/contact/agent_bodies.h"
#include "envs/contact/contact_config.h"
#include "envs/contact/planar_world.h"
#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct BulletBenchOptions {
  std::vector<int> agents = {4};
  std::vector<int> worlds = {1};
  std::vector<std::string> kinds = {"bare", "PlanarWorld"};
  int substeps = envs::contact::TransportConfig{}.substeps;  // one Transport env step
  double min_time_s = 0.5;
};

constexpr float kSubstep = 0.02f;
constexpr float kBoxHalf = 0.15f, kDiscRadius = 0.05f, kArenaHalf = 1.0f, kWallHalf = 0.05f;
constexpr float kBoxMass = 5.0f, kDiscMass = 1.0f;

// Transport's materials (its config's defaults).
struct Materials {
  envs::contact::BodyMaterial box, disc;
  Materials() {
    const envs::contact::TransportConfig transport;
    box.mass = kBoxMass;
    box.linear_damping = static_cast<float>(transport.box_damping);
    box.angular_damping = static_cast<float>(transport.box_angular_damping);
    box.friction = static_cast<float>(transport.physics.friction);
    disc.mass = kDiscMass;
    disc.linear_damping = static_cast<float>(transport.physics.agent_damping);
    disc.friction = static_cast<float>(transport.physics.friction);
  }
};

// Where disc i of n starts (on the box's face) and the force that pushes it into the box.
std::pair<btVector3, btVector3> disc_start(int i, int n) {
  const float angle = 2.0f * static_cast<float>(M_PI) * i / n;
  const btVector3 dir(std::cos(angle), std::sin(angle), 0);
  const float reach = kBoxHalf / std::max(std::abs(dir.x()), std::abs(dir.y())) + kDiscRadius;
  return {reach * dir, -0.5f * dir};
}

class Substepper {
 public:
  virtual ~Substepper() = default;
  virtual void substep() = 0;
};

class BareWorld : public Substepper {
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
    const Materials m;
    // Box in the middle, free in the plane.
    add(std::make_unique<btBoxShape>(btVector3(kBoxHalf, kBoxHalf, 0.1f)), m.box, {0, 0}, true);
    // Discs around it, on its faces, each pushed toward the centre.
    for (int i = 0; i < num_discs; ++i) {
      const auto [at, force] = disc_start(i, num_discs);
      btRigidBody* disc =
          add(std::make_unique<btSphereShape>(kDiscRadius), m.disc, {at.x(), at.y()}, false);
      pushed_.push_back({disc, force});
    }
    // Arena walls.
    const float outer = kArenaHalf + 2.0f * kWallHalf;
    const std::array<std::array<float, 4>, 4> walls = {
        {{kArenaHalf + kWallHalf, 0, kWallHalf, outer},
         {-kArenaHalf - kWallHalf, 0, kWallHalf, outer},
         {0, kArenaHalf + kWallHalf, kArenaHalf, kWallHalf},
         {0, -kArenaHalf - kWallHalf, kArenaHalf, kWallHalf}}};
    envs::contact::BodyMaterial wall;
    wall.mass = 0.0f;
    wall.friction = m.box.friction;
    for (const auto& w : walls) {
      add(std::make_unique<btBoxShape>(btVector3(w[2], w[3], 0.1f)), wall, {w[0], w[1]}, false);
    }
  }
  ~BareWorld() {
    for (auto it = bodies_.rbegin(); it != bodies_.rend(); ++it) world_.removeRigidBody(it->get());
  }

  void substep() override {
    for (const auto& [body, force] : pushed_) body->applyCentralForce(force);
    world_.stepSimulation(kSubstep, 0);
  }

 private:
  btRigidBody* add(std::unique_ptr<btCollisionShape> shape,
                   const envs::contact::BodyMaterial& material, std::array<float, 2> at,
                   bool turns) {
    const float mass = material.mass;
    btVector3 inertia(0, 0, 0);
    if (mass > 0.0f) shape->calculateLocalInertia(mass, inertia);
    btTransform t;
    t.setIdentity();
    t.setOrigin(btVector3(at[0], at[1], 0));
    auto state = std::make_unique<btDefaultMotionState>(t);
    btRigidBody::btRigidBodyConstructionInfo info(mass, state.get(), shape.get(), inertia);
    info.m_linearDamping = material.linear_damping;
    info.m_angularDamping = material.angular_damping;
    info.m_friction = material.friction;
    auto body = std::make_unique<btRigidBody>(info);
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

// The same bodies in the contact envs' PlanarWorld.
class PlanarBareWorld : public Substepper {
 public:
  PlanarBareWorld(int num_discs, envs::contact::BulletPipeline pipeline) : world_(pipeline) {
    using envs::contact::BodyState;
    using envs::contact::Motion;
    const Materials m;
    if (pipeline != envs::contact::BulletPipeline::kBulletDefaults) {
      world_.set_solver_stopping(
          envs::contact::solver_stopping(envs::contact::TransportConfig{}.physics));
    }
    world_.set_state(world_.add_box(Eigen::Vector2f(kBoxHalf, kBoxHalf), Motion::kFree, m.box),
                     BodyState{});
    for (int i = 0; i < num_discs; ++i) {
      const auto [at, force] = disc_start(i, num_discs);
      const int disc = world_.add_disc(kDiscRadius, Motion::kTranslating, m.disc);
      BodyState s;
      s.position = Eigen::Vector2f(at.x(), at.y());
      world_.set_state(disc, s);
      discs_.push_back(disc);
      forces_.push_back(Eigen::Vector2f(force.x(), force.y()));
    }
    world_.add_arena_walls(kArenaHalf, 2.0f * kWallHalf);
  }
  void substep() override {
    for (size_t i = 0; i < discs_.size(); ++i) world_.apply_force(discs_[i], forces_[i]);
    world_.step(kSubstep);
  }

 private:
  envs::contact::PlanarWorld world_;
  std::vector<int> discs_;
  std::vector<Eigen::Vector2f> forces_;
};

struct BulletCase {
  const char* world;  // "bare" or "PlanarWorld"
  const char* pipeline;  // "stock" (bare: Bullet's defaults), "bullet_defaults" or "planar"
  const char* sphere_box;
};
constexpr BulletCase kCases[] = {{"bare", "stock", "gjk"},
                                 {"bare", "stock", "analytic"},
                                 {"PlanarWorld", "bullet_defaults", "analytic"},
                                 {"PlanarWorld", "stock", "analytic"},
                                 {"PlanarWorld", "planar", "analytic"}};

envs::contact::BulletPipeline pipeline_of(const BulletCase& c) {
  using envs::contact::BulletPipeline;
  const std::string name = c.pipeline;
  if (name == "planar") return BulletPipeline::kPlanar;
  return name == "bullet_defaults" ? BulletPipeline::kBulletDefaults : BulletPipeline::kStock;
}

std::unique_ptr<Substepper> make_world(const BulletCase& c, int num_discs) {
  if (std::string(c.world) == "PlanarWorld") {
    return std::make_unique<PlanarBareWorld>(num_discs, pipeline_of(c));
  }
  return std::make_unique<BareWorld>(num_discs, std::string(c.sphere_box) == "analytic");
}

// W copies of case c's world with n discs, stepped in turn, options.substeps substeps each.
nlohmann::json time_worlds(const BulletCase& c, int n, int w, const BulletBenchOptions& options) {
  std::vector<std::unique_ptr<Substepper>> worlds;
  for (int i = 0; i < w; ++i) {
    worlds.push_back(make_world(c, n));
    for (int k = 0; k < 50; ++k) worlds.back()->substep();  // contacts established
  }
  const int substeps = options.substeps;
  std::vector<bench::BenchCase> cases = {
      {"bullet/N=" + std::to_string(n) + "/worlds=" + std::to_string(w) + "/world=" + c.world +
           "/pipeline=" + c.pipeline + "/sphere_box=" + c.sphere_box,
       [&](benchmark::State& state) {
         for (auto _ : state) {
           for (auto& world : worlds) {
             for (int k = 0; k < substeps; ++k) world->substep();
           }
         }
       },
       {{"N", n},
        {"worlds", w},
        {"substeps", substeps},
        {"world", c.world},
        {"pipeline", c.pipeline},
        {"sphere_box", c.sphere_box}}}};
  auto row = bench::run_bench_cases(cases, bench::BenchOptions{options.min_time_s}).at(0);
  row["us_per_substep"] =
      row["real_time_s"].get<double>() * 1e6 / (static_cast<double>(w) * substeps);
  return row;
}
}  // namespace

Command add_bench_bullet(CLI::App& bench) {
  auto options = std::make_shared<BulletBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "bullet", "Microseconds per substep of a bare Bullet world with Transport's bodies");
  app->add_option("--agents", options->agents, "Disc counts N")
      ->delimiter(',')
      ->check(CLI::Range(1, 64));
  app->add_option("--worlds", options->worlds,
                  "World counts W: W copies stepped in turn, each for --substeps substeps")
      ->delimiter(',')
      ->check(CLI::Range(1, 1 << 16));
  app->add_option("--world", options->kinds, "Worlds to time: bare, PlanarWorld")
      ->check(CLI::IsMember({"bare", "PlanarWorld"}))
      ->capture_default_str();
  app->add_option("--substeps", options->substeps, "Substeps per world per turn")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  return {app, [options](Registries&) {
            nlohmann::json rows = nlohmann::json::array();
            for (int n : options->agents) {
              for (int w : options->worlds) {
                for (const BulletCase& c : kCases) {
                  if (std::find(options->kinds.begin(), options->kinds.end(), c.world) ==
                      options->kinds.end()) {
                    continue;
                  }
                  rows.push_back(time_worlds(c, n, w, *options));
                }
              }
            }
            std::cout << nlohmann::json{{"benchmark", "bullet"}, {"results", rows}}.dump(2) << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
