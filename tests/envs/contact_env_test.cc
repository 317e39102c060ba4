// Numbers of the contact envs worked out by hand: a free Bullet body against the closed form of
// its integrator, a contact force against the force it balances, a restarted world against a new
// one, rewards and costs on hand-built scenes, scripted controllers that push the box and turn the
// wheel, and a 200-step ReverseTransport gold trajectory (tests/data/reverse_transport_gold.json).
//
// Regenerate the gold file after a deliberate physics change with
//   SMARL_REGENERATE_GOLD=1 ./tests/envs/smarl_envs_tests --gtest_filter='ReverseTransportGold.*'
// (it rewrites the file in the source tree; commit it with the change that explains it).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include "envs/contact/contact_envs.h"
#include "envs/contact/planar_world.h"
#include "tests/testing/test_paths.h"

namespace smarl::envs::contact {
namespace {

using V2 = Eigen::Vector2f;
const EnvBuildOptions kOne{1, 1};
constexpr float kPi = static_cast<float>(M_PI);

V2 unit(const V2& v) { return v / std::max(v.norm(), 1e-9f); }

torch::Tensor actions_of(const std::vector<V2>& u) {
  std::vector<float> flat;
  for (const auto& a : u) flat.insert(flat.end(), {a.x(), a.y()});
  return torch::tensor(flat).reshape({1, static_cast<int64_t>(u.size()), 2});
}

// The agents' positions over 60 steps from the reset of seed 7, each agent pushed toward the arena
// centre (into the box, the bar, each other): [60 x N x 2].
template <class Env, class Task, class Config>
std::vector<float> agent_path(const Config& config) {
  Env env(config, kOne);
  env.reset({7});
  auto& task = env.template task<Task>(0);
  std::vector<float> out;
  for (int t = 0; t < 60; ++t) {
    std::vector<V2> u;
    for (const auto& p : task.scene().agents) u.push_back(unit(-p));
    env.step(actions_of(u));
    for (const auto& p : task.scene().agents) out.insert(out.end(), {p.x(), p.y()});
  }
  return out;
}

// Every contact env hands ContactPhysics' solver stopping to its world: with Bullet's stopping
// (threshold 0) the same pushes move the agents otherwise, and a threshold of 1e-10 set by hand
// is the default's path.
template <class Env, class Task, class Config>
void expect_solver_stopping_applied() {
  const std::vector<float> envs_default = agent_path<Env, Task>(Config{});
  Config bullets;
  bullets.physics.solver_residual_threshold = 0.0;
  Config by_hand;
  by_hand.physics.solver_residual_threshold = 1e-10;
  const std::vector<float> with_bullets = agent_path<Env, Task>(bullets);
  const std::vector<float> with_by_hand = agent_path<Env, Task>(by_hand);
  EXPECT_NE(with_bullets, envs_default);
  EXPECT_EQ(with_by_hand, envs_default);
}

// ---- The Bullet world ----------------------------------------------------------------------

// Bullet's step: v <- (1 - d)^h v + (F / m) h (damping, then the solver's force impulse), then
// x <- x + v h. With c = (1 - d)^h and a = F / m, after k steps from rest
//   v_k = a h (1 - c^k) / (1 - c),   x_k = a h^2 / (1 - c) (k - c (1 - c^k) / (1 - c)),
// which for d = 0 is v_k = a h k and x_k = a h^2 k (k + 1) / 2.
TEST(PlanarWorld, FreeBodyUnderAConstantForceMatchesTheClosedForm) {
  PlanarWorld world;
  BodyMaterial m;
  m.mass = 2.0f;
  const int body = world.add_disc(0.05f, Motion::kTranslating, m);
  world.set_state(body, BodyState{V2(0.1f, -0.2f), 0.0f, V2::Zero(), 0.0f});
  const V2 force(0.6f, -0.3f);
  const float h = 0.02f;
  const int k = 50;
  for (int s = 0; s < k; ++s) {
    world.apply_force(body, force);
    world.step(h);
  }
  const BodyState end = world.state(body);
  const V2 a = force / 2.0f;
  const V2 x = a * h * h * k * (k + 1) / 2.0f;  // (0.153, -0.0765)
  EXPECT_NEAR(end.position.x() - 0.1f, x.x(), 1e-3f);
  EXPECT_NEAR(end.position.y() + 0.2f, x.y(), 1e-3f);
  EXPECT_NEAR(end.position.x() - 0.1f, 0.153f, 1e-4f);
  EXPECT_NEAR(end.velocity.x(), a.x() * h * k, 1e-5f);  // 0.3
  // The continuous 1/2 a T^2 (0.15) differs by a h T / 2 = 0.003: the integrator is the one above.
  EXPECT_GT(std::abs(end.position.x() - 0.1f - 0.15f), 2e-3f);
}

TEST(PlanarWorld, DampedFreeBodyMatchesTheClosedForm) {
  PlanarWorld world;
  BodyMaterial m;
  m.mass = 1.0f;
  m.linear_damping = 0.944f;
  const int body = world.add_disc(0.03f, Motion::kTranslating, m);
  world.set_state(body, BodyState{});
  const float h = 0.02f, a = 0.5f;
  const int k = 100;
  for (int s = 0; s < k; ++s) {
    world.apply_force(body, V2(a, 0.0f));
    world.step(h);
  }
  const double c = std::pow(1.0 - 0.944, h), ck = std::pow(c, k);
  const double v = a * h * (1 - ck) / (1 - c);                          // 0.1629
  const double x = a * h * h / (1 - c) * (k - c * (1 - ck) / (1 - c));  // 0.2688
  const BodyState end = world.state(body);
  EXPECT_NEAR(end.velocity.x(), v, 1e-4);
  EXPECT_NEAR(end.position.x(), x, 1e-3);
  EXPECT_NEAR(end.position.y(), 0.0f, 1e-7f);
  // Close to the terminal speed a h / (1 - c) = 0.1785 (continuous damping: a / -ln(1 - d) =
  // 0.1735).
  EXPECT_NEAR(end.velocity.x(), 0.1779f, 1e-3f);
}

TEST(PlanarWorld, ContactForceBalancesThePushAgainstAWall) {
  PlanarWorld world;
  BodyMaterial m;
  m.linear_damping = 0.944f;
  const int disc = world.add_disc(0.03f, Motion::kTranslating, m);
  world.add_arena_walls(0.5f, 0.1f);  // bodies 1..4: right, left, top, bottom
  world.set_state(disc, BodyState{V2(0.4f, 0.0f), 0.0f, V2::Zero(), 0.0f});
  for (int s = 0; s < 200; ++s) {
    world.apply_force(disc, V2(0.5f, 0.0f));
    world.step(0.02f);
  }
  // At rest against the right wall (x = 0.5 - r), the wall pushes back with -0.5.
  const BodyState end = world.state(disc);
  EXPECT_NEAR(end.position.x(), 0.47f, 2e-3f);
  EXPECT_NEAR(end.velocity.x(), 0.0f, 1e-3f);
  const V2 f = world.contact_force(disc, 1);
  EXPECT_NEAR(f.x(), -0.5f, 1e-2f);
  EXPECT_NEAR(f.y(), 0.0f, 1e-4f);
  EXPECT_NEAR(world.contact_force(1, disc).x(), 0.5f, 1e-2f);
  EXPECT_EQ(world.contact_force(disc, 2).norm(), 0.0f);
}

// Disc-box contacts go through the analytic sphere-box test: the normal is from the nearest point
// on the box to the disc's centre. At a corner that is the diagonal: a disc pushed along it comes to
// rest with its centre r from the corner on the diagonal, and the box pushes back along it.
TEST(PlanarWorld, DiscPushedIntoABoxCornerRestsOnTheDiagonal) {
  PlanarWorld world;
  BodyMaterial m;
  m.linear_damping = 0.944f;
  const int disc = world.add_disc(0.03f, Motion::kTranslating, m);
  const int box = world.add_box(V2(0.1f, 0.1f), Motion::kStatic, BodyMaterial{});
  world.set_state(box, BodyState{});
  world.set_state(disc, BodyState{V2(0.16f, 0.16f), 0.0f, V2::Zero(), 0.0f});
  const V2 push = -0.5f * V2(1.0f, 1.0f).normalized();
  for (int s = 0; s < 300; ++s) {
    world.apply_force(disc, push);
    world.step(0.02f);
  }
  const BodyState end = world.state(disc);
  const float at = 0.1f + 0.03f / std::sqrt(2.0f);  // 0.1212
  EXPECT_NEAR(end.position.x(), at, 2e-3f);
  EXPECT_NEAR(end.position.y(), at, 2e-3f);
  EXPECT_NEAR(end.position.x(), end.position.y(), 1e-6f);  // on the diagonal
  const V2 f = world.contact_force(disc, box);
  EXPECT_NEAR(f.x(), -push.x(), 1e-2f);
  EXPECT_NEAR(f.y(), -push.y(), 1e-2f);
}

// A disc whose centre starts inside a box, 0.01 from its +x face and 0.19 from the others, leaves
// through that face: it ends touching it (x = 0.1 + r) on the same line y = 0.
TEST(PlanarWorld, DiscStartingInsideABoxLeavesThroughTheNearestFace) {
  PlanarWorld world;
  const int disc = world.add_disc(0.03f, Motion::kTranslating, BodyMaterial{});
  const int box = world.add_box(V2(0.1f, 0.1f), Motion::kStatic, BodyMaterial{});
  world.set_state(box, BodyState{});
  world.set_state(disc, BodyState{V2(0.09f, 0.0f), 0.0f, V2::Zero(), 0.0f});
  for (int s = 0; s < 100; ++s) world.step(0.02f);
  const BodyState end = world.state(disc);
  EXPECT_GT(end.position.x(), 0.1f + 0.03f - 2e-3f);
  EXPECT_GT(end.velocity.x(), 0.0f);
  EXPECT_EQ(end.position.y(), 0.0f);
}

TEST(PlanarWorld, PinnedBodyOnlyTurnsAndItsSpeedIsClamped) {
  PlanarWorld world;
  BodyMaterial bar;
  bar.mass = 15.0f;
  bar.inertia = 5.0f;
  const int b = world.add_box(V2(1.0f, 0.025f), Motion::kPinned, bar);
  world.set_max_angular_speed(b, 0.6f);
  world.set_state(b, BodyState{V2::Zero(), 0.0f, V2::Zero(), 2.0f});
  world.step(0.02f);
  const BodyState s = world.state(b);
  EXPECT_EQ(s.position, V2::Zero());
  EXPECT_NEAR(s.angular_velocity, 0.6f, 1e-6f);
  EXPECT_NEAR(s.angle, 2.0f * 0.02f, 1e-5f);  // the clamp acts after the step
}

// Pushes 3 discs into a hollow box and each other; used twice below.
void push_scene(PlanarWorld& world, int steps) {
  for (int s = 0; s < steps; ++s) {
    world.apply_force(1, V2(0.5f, 0.2f));
    world.apply_force(2, V2(0.4f, -0.3f));
    world.apply_force(3, V2(-0.2f, 0.5f));
    world.step(0.02f);
  }
}
void build_scene(PlanarWorld& world) {
  BodyMaterial m;
  m.mass = 10.0f;
  m.linear_damping = 0.944f;
  world.add_hollow_box(V2(0.3f, 0.3f), 0.02f, Motion::kTranslating, m);
  m.mass = 1.0f;
  for (int i = 0; i < 3; ++i) world.add_disc(0.03f, Motion::kTranslating, m);
  world.add_arena_walls(1.2f, 0.1f);
}
void set_start(PlanarWorld& world) {
  world.set_state(0, BodyState{V2(0.1f, 0.0f), 0.0f, V2::Zero(), 0.0f});
  world.set_state(1, BodyState{V2(0.0f, 0.0f), 0.0f, V2::Zero(), 0.0f});
  world.set_state(2, BodyState{V2(0.1f, 0.1f), 0.0f, V2::Zero(), 0.0f});
  world.set_state(3, BodyState{V2(0.2f, -0.1f), 0.0f, V2::Zero(), 0.0f});
}

TEST(PlanarWorld, RestartedWorldStepsBitwiseLikeANewOne) {
  PlanarWorld used, fresh;
  build_scene(used);
  build_scene(fresh);
  // An episode elsewhere with contacts (manifolds, warm-start impulses) in the used world.
  used.restart();
  used.set_state(0, BodyState{V2(-0.5f, 0.3f), 0.0f, V2::Zero(), 0.0f});
  used.set_state(1, BodyState{V2(-0.5f, 0.3f), 0.0f, V2::Zero(), 0.0f});
  used.set_state(2, BodyState{V2(-0.45f, 0.32f), 0.0f, V2::Zero(), 0.0f});
  used.set_state(3, BodyState{V2(-0.3f, 0.1f), 0.0f, V2::Zero(), 0.0f});
  push_scene(used, 300);
  used.restart();
  set_start(used);
  fresh.restart();
  set_start(fresh);
  push_scene(used, 300);
  push_scene(fresh, 300);
  for (int b = 0; b < 4; ++b) {
    EXPECT_EQ(used.state(b).position, fresh.state(b).position) << "body " << b;
    EXPECT_EQ(used.state(b).velocity, fresh.state(b).velocity) << "body " << b;
  }
  // The discs did touch the walls of the box (else the test would not exercise contacts).
  EXPECT_GT(std::abs(fresh.state(0).position.x() - 0.1f), 0.05f);
}

// ---- ReverseTransport ----------------------------------------------------------------------

ReverseTransportScene rt_scene() {
  ReverseTransportScene s;
  s.box = V2(0.0f, 0.0f);
  s.goal = V2(0.3f, 0.4f);
  s.agents = {V2(-0.1f, 0.0f), V2(-0.04f, 0.0f), V2(0.2f, 0.2f)};
  s.agent_velocities.assign(3, V2::Zero());
  s.obstacles = {V2(0.1f, 0.0f), V2(0.0f, -0.5f), V2(-0.6f, 0.0f)};
  return s;
}

TEST(ReverseTransport, RewardCostAndFeaturesOfAHandBuiltScene) {
  ReverseTransport env(ReverseTransportConfig{}, kOne);
  env.task<ReverseTransportTask>(0).set_scene(rt_scene());
  const float* cost = nullptr;
  torch::Tensor c = env.cost();
  cost = c.data_ptr<float>();
  // Agents 0 and 1 are 0.06 apart: h = 4 (0.06 + 0.005 - 0.06) = 0.02 -> 0.52. Agent 2 is far.
  EXPECT_NEAR(cost[0], 0.52f, 1e-5f);
  EXPECT_NEAR(cost[2], 0.52f, 1e-5f);
  EXPECT_EQ(cost[4], -1.0f);
  // The box centre is 0.1 from obstacle 0: h = 2 (0.15 - 0.1) = 0.1 -> 0.6 for every agent.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(cost[2 * i + 1], 0.6f, 1e-5f);
  // D = 0.5: -0.01 * 0.5 - 0.001.
  StepResult r = env.step(torch::zeros({1, 3, 2}));
  EXPECT_NEAR(r.reward[0].item<float>(), -0.006f, 1e-7f);
  const auto g = env.graph();
  const auto x = g.nodes[0][2];
  // Agent 2 at (0.2, 0.2) in a box of inner half 0.3: max(|dx|, |dy|) = 0.2 < 0.265, no contact.
  EXPECT_EQ(x[10].item<float>(), 0.0f);
  // Obstacles sorted by distance from the box: 0 (0.1), 1 (0.5), 2 (0.6).
  EXPECT_NEAR(x[11].item<float>(), 1.0f, 1e-3f);   // unit vector (0.1, 0) / sqrt(0.01 + 1e-6)
  EXPECT_NEAR(x[14].item<float>(), -1.0f, 1e-3f);  // second: (0, -1)
  EXPECT_NEAR(x[17].item<float>(), std::sqrt(0.01f + 1e-6f), 1e-4f);
  EXPECT_NEAR(x[18].item<float>(), std::sqrt(0.25f + 1e-6f), 1e-4f);
  EXPECT_NEAR(x[19].item<float>(), std::sqrt(0.36f + 1e-6f), 1e-4f);
  EXPECT_EQ(g.senders[0][0][0].item<int64_t>(), 1);  // agent 0's slots: agents 1, 2
  EXPECT_EQ(g.senders[0][0][1].item<int64_t>(), 2);
}

// eval/goal_rate: 1 when the box centre is within kDist2Goal = 0.01 of the goal, else 0.
TEST(ReverseTransport, GoalRateIsOneWithTheBoxWithinTheGoalRadius) {
  ReverseTransport env(ReverseTransportConfig{}, EnvBuildOptions{3, 1});
  ReverseTransportScene s = rt_scene();  // box (0, 0), goal (0.3, 0.4): 0.5 away
  env.task<ReverseTransportTask>(0).set_scene(s);
  s.goal = V2(0.0f, 0.009f);
  env.task<ReverseTransportTask>(1).set_scene(s);
  s.goal = V2(0.0f, 0.011f);
  env.task<ReverseTransportTask>(2).set_scene(s);
  const torch::Tensor rate = env.goal_rate(envs::GoalRadius::kReward);
  EXPECT_EQ(rate[0].item<double>(), 0.0);
  EXPECT_EQ(rate[1].item<double>(), 1.0);
  EXPECT_EQ(rate[2].item<double>(), 0.0);
}

TEST(ReverseTransport, AgentAgainstAWallIsInContact) {
  ReverseTransport env(ReverseTransportConfig{}, kOne);
  ReverseTransportScene s = rt_scene();
  s.obstacles = {V2(0.6f, 0.6f), V2(0.6f, -0.6f), V2(-0.6f, 0.6f)};
  env.task<ReverseTransportTask>(0).set_scene(s);
  // Agent 2 pushes right for 5 steps (2 s): it reaches the wall at x = 0.3 - 0.03.
  for (int t = 0; t < 5; ++t) env.step(actions_of({V2::Zero(), V2::Zero(), V2(1, 0)}));
  const auto x = env.graph().nodes[0][2];
  const float box_x = x[4].item<float>();
  EXPECT_NEAR(x[0].item<float>() - box_x, 0.27f, 2e-3f);
  EXPECT_EQ(x[10].item<float>(), 1.0f);
  EXPECT_GT(box_x, 1e-3f);  // and the box moved along
}

float box_goal_distance(const ReverseTransportScene& s) { return (s.goal - s.box).norm(); }

TEST(ReverseTransport, ScriptedPushFromInsideMovesTheBoxToItsGoal) {
  constexpr int kEnvs = 4;
  ReverseTransport env(ReverseTransportConfig{}, EnvBuildOptions{kEnvs, 2});
  env.reset({11, 12, 13, 14});
  std::vector<float> start(kEnvs);
  for (int b = 0; b < kEnvs; ++b)
    start[b] = box_goal_distance(env.task<ReverseTransportTask>(b).scene());
  for (int t = 0; t < 40; ++t) {
    torch::Tensor a = torch::zeros({kEnvs, 3, 2});
    for (int b = 0; b < kEnvs; ++b) {
      const auto s = env.task<ReverseTransportTask>(b).scene();
      const V2 d = unit(s.goal - s.box);
      for (int i = 0; i < 3; ++i) {
        a[b][i][0] = d.x();
        a[b][i][1] = d.y();
      }
    }
    env.step(a);
  }
  // 3 x 0.5 N on 13 kg, all damped at -ln(0.056) = 2.88 /s: 0.040 m/s, 0.016 per step once the
  // agents reach the wall, so about 0.6 in 40 steps (16 s) from a start 0.95-0.98 away.
  for (int b = 0; b < kEnvs; ++b) {
    const float end = box_goal_distance(env.task<ReverseTransportTask>(b).scene());
    EXPECT_GT(start[b], 0.94f);
    EXPECT_LT(end, start[b] - 0.45f) << "env " << b;
  }
}

TEST(ReverseTransport, BoxPushedOntoAnObstacleIsUnsafe) {
  ReverseTransport env(ReverseTransportConfig{}, kOne);
  ReverseTransportScene s = rt_scene();
  s.agents = {V2(0.0f, 0.0f), V2(0.0f, 0.1f), V2(0.0f, -0.1f)};
  s.obstacles = {V2(0.5f, 0.0f), V2(0.0f, -0.9f), V2(-0.9f, 0.0f)};
  env.task<ReverseTransportTask>(0).set_scene(s);
  EXPECT_LT(env.cost()[0][0][1].item<float>(), 0.0f);  // box centre 0.5 away
  float last = 0.0f;
  for (int t = 0; t < 40; ++t) {
    StepResult r = env.step(actions_of({V2(1, 0), V2(1, 0), V2(1, 0)}));
    last = r.cost[0][0][1].item<float>();
    if (last > 0.0f) break;
  }
  EXPECT_GT(last, 0.0f);
}

// The gold trajectory: seed 2024, open-loop actions u_i(t) = clip(0.8 d + 0.5 (cos(0.07 t + 2 i),
// sin(0.11 t + i))), d the unit vector from box to goal at reset; box and agent positions of every
// step. Tolerance 1e-4.
TEST(ReverseTransportGold, TwoHundredStepsReproduceTheStoredTrajectory) {
  const std::string path =
      std::string(smarl::testing::kSourceDir) + "/tests/data/reverse_transport_gold.json";
  ReverseTransport env(ReverseTransportConfig{}, kOne);
  env.reset({2024});
  auto& task = env.task<ReverseTransportTask>(0);
  const auto start = task.scene();
  const V2 d = unit(start.goal - start.box);
  nlohmann::json box = nlohmann::json::array(), agents = nlohmann::json::array();
  for (int t = 0; t < 200; ++t) {
    std::vector<V2> u;
    for (int i = 0; i < 3; ++i) {
      const V2 wobble(std::cos(0.07f * t + 2.0f * i), std::sin(0.11f * t + i));
      u.push_back((0.8f * d + 0.5f * wobble).cwiseMax(-1.0f).cwiseMin(1.0f));
    }
    env.step(actions_of(u));
    const auto s = task.scene();
    box.push_back({s.box.x(), s.box.y()});
    nlohmann::json row = nlohmann::json::array();
    for (const auto& p : s.agents) {
      row.push_back(p.x());
      row.push_back(p.y());
    }
    agents.push_back(row);
  }
  if (std::getenv("SMARL_REGENERATE_GOLD") != nullptr) {
    std::ofstream out(path);
    ASSERT_TRUE(out.good()) << "cannot write " << path;
    out << nlohmann::json{{"env", "ReverseTransport"},
                          {"seed", 2024},
                          {"steps", 200},
                          {"box", box},
                          {"agents", agents}}
               .dump(1)
        << "\n";
    GTEST_SKIP() << "wrote " << path;
  }
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << "missing " << path;
  const nlohmann::json gold = nlohmann::json::parse(in);
  ASSERT_EQ(gold["box"].size(), 200u);
  // The box travelled (not a trajectory of a box at rest).
  EXPECT_GT(
      (V2(gold["box"][199][0].get<float>(), gold["box"][199][1].get<float>()) - start.box).norm(),
      0.2f);
  for (int t = 0; t < 200; ++t) {
    for (int c = 0; c < 2; ++c) {
      ASSERT_NEAR(box[t][c].get<float>(), gold["box"][t][c].get<float>(), 1e-4f) << "step " << t;
    }
    for (int c = 0; c < 6; ++c) {
      ASSERT_NEAR(agents[t][c].get<float>(), gold["agents"][t][c].get<float>(), 1e-4f)
          << "step " << t << " agent value " << c;
    }
  }
}

TEST(ReverseTransport, AResetWorldForgetsThePreviousEpisode) {
  ReverseTransport used(ReverseTransportConfig{}, kOne), fresh(ReverseTransportConfig{}, kOne);
  torch::manual_seed(3);
  std::vector<torch::Tensor> actions;
  for (int t = 0; t < 30; ++t) actions.push_back(torch::rand({1, 3, 2}) * 2 - 1);
  used.reset({5});
  for (const auto& a : actions) used.step(a);
  used.reset({6});
  for (const auto& a : actions) used.step(a);
  used.reset({5});
  fresh.reset({5});
  for (const auto& a : actions) {
    const StepResult x = used.step(a), y = fresh.step(a);
    ASSERT_TRUE(torch::equal(x.graph.nodes, y.graph.nodes));
  }
}

// ---- Transport -----------------------------------------------------------------------------

TransportScene transport_scene() {
  TransportScene s;
  s.box.position = V2(0.5f, 0.0f);
  s.goal = V2(-0.5f, 0.0f);
  s.agents = {V2(0.8f, 0.0f), V2(0.8f, 0.2f), V2(0.8f, -0.2f)};
  s.agent_velocities.assign(3, V2::Zero());
  s.obstacles = {V2(0.0f, 0.6f), V2(0.0f, -0.6f), V2(-0.2f, 0.8f)};
  return s;
}

TEST(Transport, CostsOfAHandBuiltScene) {
  Transport env(TransportConfig{}, kOne);
  TransportScene s = transport_scene();
  s.agents[0] = V2(0.0f, 0.48f);  // 0.12 from obstacle 0: h = 2 (0.05 + 0.1 - 0.12) = 0.06
  s.agents[1] = V2(0.8f, 0.0f);
  s.agents[2] = V2(0.8f, 0.11f);     // 0.11 from agent 1: h = 4 (0.1 + 0.005 - 0.11) = -0.02
  s.box.position = V2(0.0f, -0.3f);  // box edge 0.15 above obstacle 1: h = 2 (0.1 - 0.15) < 0
  env.task<TransportTask>(0).set_scene(s);
  const torch::Tensor c = env.cost()[0];
  EXPECT_NEAR(c[0][1].item<float>(), 0.56f, 1e-5f);
  EXPECT_NEAR(c[1][0].item<float>(), -0.52f, 1e-5f);
  EXPECT_EQ(c[0][0].item<float>(), -1.0f);
  EXPECT_NEAR(c[1][1].item<float>(), 2 * (0.1f - 0.15f) - 0.5f, 1e-5f);  // -0.6, from the box
  // The box 0.1 lower: its edge 0.05 into obstacle 1's disc: h = 2 (0.1 - 0.05) -> 0.6.
  s.box.position = V2(0.0f, -0.4f);
  env.task<TransportTask>(0).set_scene(s);
  EXPECT_NEAR(env.cost()[0][1][1].item<float>(), 0.6f, 1e-5f);
}

// eval/goal_rate: 1 when the box centre is within kDist2Goal = 0.01 of the goal, else 0.
TEST(Transport, GoalRateIsOneWithTheBoxWithinTheGoalRadius) {
  Transport env(TransportConfig{}, EnvBuildOptions{3, 1});
  TransportScene s = transport_scene();     // goal (-0.5, 0)
  env.task<TransportTask>(0).set_scene(s);  // box 1.0 from the goal
  s.box.position = V2(-0.494f, 0.0075f);    // |(0.006, 0.0075)| = 0.0096: inside
  env.task<TransportTask>(1).set_scene(s);
  s.box.position = V2(-0.492f, 0.0075f);  // |(0.008, 0.0075)| = 0.01097: outside
  env.task<TransportTask>(2).set_scene(s);
  const torch::Tensor rate = env.goal_rate(envs::GoalRadius::kReward);
  ASSERT_EQ(rate.sizes(), torch::IntArrayRef({3}));
  EXPECT_EQ(rate.scalar_type(), torch::kFloat64);
  EXPECT_EQ(rate[0].item<double>(), 0.0);
  EXPECT_EQ(rate[1].item<double>(), 1.0);
  EXPECT_EQ(rate[2].item<double>(), 0.0);
}

TEST(Transport, GraphHoldsBoxGoalAndObstacleSlots) {
  Transport env(TransportConfig{}, kOne);
  env.task<TransportTask>(0).set_scene(transport_scene());
  const auto g = env.graph();
  EXPECT_EQ(g.nodes.sizes(), torch::IntArrayRef({1, 8, 12}));
  EXPECT_EQ(g.node_type[0][3].item<int64_t>(), static_cast<int64_t>(core::NodeType::kObject));
  EXPECT_EQ(g.node_type[0][4].item<int64_t>(), static_cast<int64_t>(core::NodeType::kGoal));
  // Agent 0's slots: agents 1, 2, box 3, goal 4, obstacles 5..7; feature p_0 - p_sender.
  EXPECT_EQ(g.senders[0][0][2].item<int64_t>(), 3);
  EXPECT_NEAR(g.edges[0][0][2][0].item<float>(), 0.3f, 1e-6f);
  EXPECT_EQ(g.senders[0][0][3].item<int64_t>(), 4);
  EXPECT_NEAR(g.edges[0][0][3][0].item<float>(), 1.3f, 1e-6f);
  EXPECT_NEAR(g.edges[0][0][4][1].item<float>(), -0.6f, 1e-6f);
  EXPECT_TRUE(g.mask.all().item<bool>());
  EXPECT_EQ(g.nodes[0][3][5].item<float>(), 1.0f);  // cos of the box angle 0
}

// Pushing controller: each agent goes round to a point behind the box (seen from the goal), then
// pushes toward the goal.
std::vector<V2> push_box(const TransportScene& s, float half) {
  const V2 d = unit(s.goal - s.box.position), perp(-d.y(), d.x());
  std::vector<V2> u;
  const int n = static_cast<int>(s.agents.size());
  for (int i = 0; i < n; ++i) {
    const V2 rel = s.agents[i] - s.box.position;
    const float along = rel.dot(d), across = rel.dot(perp);
    const float offset = (i - 0.5f * (n - 1)) * 0.1f;
    const float side = across >= 0.0f ? 1.0f : -1.0f;
    const float r = TransportTask::kAgentRadius;
    V2 cmd;
    if (along < -half - 0.5f * r) {
      // Behind the box: line up at the own offset, then push toward the goal.
      const bool lined_up = std::abs(across - offset) < 0.05f;
      const float back = -(half + r) - (lined_up ? 0.0f : 0.05f);
      cmd = 4.0f * (s.box.position + back * d + offset * perp - s.agents[i]);
      if (lined_up) cmd += d;
    } else if (std::abs(across) < half + r + 0.06f) {
      cmd = side * perp;  // in front of or beside the box: first sideways until clear of it
    } else {
      cmd = -d + 2.0f * (side * (half + r + 0.1f) - across) * perp;  // then back past it
    }
    u.push_back(cmd.cwiseMax(-1.0f).cwiseMin(1.0f));
  }
  return u;
}

TEST(Transport, ScriptedPushMovesTheBoxToItsGoal) {
  constexpr int kEnvs = 4;
  TransportConfig config;
  Transport env(config, EnvBuildOptions{kEnvs, 2});
  env.reset({21, 22, 23, 24});
  std::vector<float> start(kEnvs);
  auto dist = [&](int b) {
    const auto s = env.task<TransportTask>(b).scene();
    return (s.goal - s.box.position).norm();
  };
  for (int b = 0; b < kEnvs; ++b) start[b] = dist(b);
  for (int t = 0; t < 60; ++t) {
    torch::Tensor a = torch::zeros({kEnvs, 3, 2});
    for (int b = 0; b < kEnvs; ++b) {
      const auto u = push_box(env.task<TransportTask>(b).scene(), 0.5f * config.box_size);
      for (int i = 0; i < 3; ++i) {
        a[b][i][0] = u[i].x();
        a[b][i][1] = u[i].y();
      }
    }
    env.step(a);
  }
  // 3 x 0.5 N on 5 + 3 kg damped at 2.88 /s: at most 0.065 m/s, 0.026 per step, so the box can
  // cover its ~1.08 in 60 steps once the agents are round it (measured: 0.02-0.77 left).
  float mean_end = 0.0f;
  for (int b = 0; b < kEnvs; ++b) {
    EXPECT_GT(start[b], 1.0f);  // 2 x 0.55 cos(<= 30 degrees / 2)
    EXPECT_LT(dist(b), start[b] - 0.25f) << "env " << b;
    mean_end += dist(b) / kEnvs;
  }
  EXPECT_LT(mean_end, 0.45f);
}

TEST(Transport, AgentDrivenIntoAnObstacleIsUnsafe) {
  Transport env(TransportConfig{}, kOne);
  TransportScene s = transport_scene();
  s.agents[0] = V2(0.0f, 0.2f);  // 0.4 below obstacle 0 at (0, 0.6)
  env.task<TransportTask>(0).set_scene(s);
  EXPECT_EQ(env.cost()[0][0][1].item<float>(), -1.0f);
  int unsafe_at = -1;
  for (int t = 0; t < 20 && unsafe_at < 0; ++t) {
    const StepResult r = env.step(actions_of({V2(0, 1), V2::Zero(), V2::Zero()}));
    if (r.cost[0][0][1].item<float>() > 0.0f) unsafe_at = t;
  }
  // Regions do not block: the agent enters once it is within 0.15 (0.25 to travel at <= 0.17 m/s).
  EXPECT_GE(unsafe_at, 2);
  EXPECT_LE(unsafe_at, 8);
  EXPECT_GT(env.cost()[0][0][1].item<float>(), 0.5f);
  EXPECT_LT(env.cost()[0][1][1].item<float>(), 0.0f);  // the others stay safe
}

// ---- Wheel ---------------------------------------------------------------------------------

WheelScene wheel_scene() {
  WheelScene s;
  s.angle = 0.0f;
  s.goal = 1.5f;
  s.avoid = -1.5f;
  s.agents = {V2(0.4f, -0.08f), V2(0.6f, -0.08f), V2(0.8f, -0.08f)};
  s.agent_velocities.assign(3, V2::Zero());
  return s;
}

TEST(Wheel, RewardAndSectorCostOfAHandBuiltScene) {
  Wheel env(WheelConfig{}, kOne);
  WheelScene s = wheel_scene();
  s.goal = -0.5f;
  s.avoid = 0.1f;  // the bar is 0.1 inside the sector: h = (pi/12 - 0.1) / pi = 0.0515
  env.task<WheelTask>(0).set_scene(s);
  const torch::Tensor c = env.cost()[0];
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(c[i][1].item<float>(), (kPi / 12 - 0.1f) / kPi + 0.5f, 1e-6f);
  // Agents 0.2 apart: h = 2 r + gap - 0.2 = -0.135 -> -0.635.
  EXPECT_NEAR(c[0][0].item<float>(), -0.635f, 1e-6f);
  EXPECT_NEAR(c[1][0].item<float>(), -0.635f, 1e-6f);
  // dg = 0.5: -0.5 (0.05 / pi)^2 - 0.005.
  const StepResult r = env.step(torch::zeros({1, 3, 2}));
  EXPECT_NEAR(r.reward[0].item<float>(), -0.5f * std::pow(0.05f / kPi, 2.0f) - 0.005f, 1e-7f);
  // Node features: sin/cos of theta, of dg and of do.
  const auto x = env.graph().nodes[0][0];
  EXPECT_NEAR(x[5].item<float>(), 1.0f, 1e-6f);
  EXPECT_NEAR(x[9].item<float>(), std::sin(0.5f), 1e-5f);
  EXPECT_NEAR(x[11].item<float>(), std::sin(-0.1f), 1e-5f);
}

// eval/goal_rate: 1 when the bar is within 1 degree (0.017453 rad) of the goal angle, else 0.
TEST(Wheel, GoalRateIsOneWithTheBarWithinOneDegreeOfTheGoal) {
  Wheel env(WheelConfig{}, EnvBuildOptions{4, 1});
  WheelScene s = wheel_scene();  // bar at 0, goal 1.5
  env.task<WheelTask>(0).set_scene(s);
  s.goal = 0.017f;  // 0.974 degrees: inside
  env.task<WheelTask>(1).set_scene(s);
  s.goal = 0.018f;  // 1.031 degrees: outside
  env.task<WheelTask>(2).set_scene(s);
  // Across the wrap: the bar at 3.14, the goal at -3.14, 2 pi - 6.28 = 0.0032 apart.
  s.angle = 3.14f;
  s.goal = -3.14f;
  s.avoid = 1.0f;
  env.task<WheelTask>(3).set_scene(s);
  const torch::Tensor rate = env.goal_rate(envs::GoalRadius::kReward);
  EXPECT_EQ(rate[0].item<double>(), 0.0);
  EXPECT_EQ(rate[1].item<double>(), 1.0);
  EXPECT_EQ(rate[2].item<double>(), 0.0);
  EXPECT_EQ(rate[3].item<double>(), 1.0);
}

TEST(Wheel, ScriptedPushTurnsTheBarToItsGoalAndReportsContactForces) {
  Wheel env(WheelConfig{}, kOne);
  env.task<WheelTask>(0).set_scene(wheel_scene());
  const float radii[3] = {0.4f, 0.6f, 0.8f};
  bool touched = false;
  for (int t = 0; t < 20; ++t) {
    const WheelScene s = env.task<WheelTask>(0).scene();
    const V2 u(std::cos(s.angle), std::sin(s.angle)), n(-u.y(), u.x());
    std::vector<V2> a;
    // Press along the bar's normal (counter-clockwise), holding each agent at its radius.
    for (int i = 0; i < 3; ++i)
      a.push_back((n + 3.0f * (radii[i] - s.agents[i].dot(u)) * u).cwiseMax(-1.0f).cwiseMin(1.0f));
    const StepResult r = env.step(actions_of(a));
    // Column 7-8: the bar pushes agent i back along -n.
    const float back = -(r.graph.nodes[0][0][7].item<float>() * n.x() +
                         r.graph.nodes[0][0][8].item<float>() * n.y());
    touched = touched || back > 0.05f;
  }
  EXPECT_TRUE(touched);
  const WheelScene end = env.task<WheelTask>(0).scene();
  // Torque 0.6 x (0.4 + 0.6 + 0.8) = 1.08 against the bar's and the agents' damping gives a steady
  // 0.26 rad/s (0.08 per step): about 1.3 rad in 20 steps, never more than 0.6 x 6 s = 3.6.
  EXPECT_GT(end.angle, 0.7f);
  EXPECT_LT(std::abs(angle_diff(end.angle, end.goal)), 0.8f);
}

TEST(Wheel, ResetKeepsAgentsOffTheBarAndApart) {
  Wheel env(WheelConfig{}, EnvBuildOptions{16, 1});
  std::vector<uint64_t> seeds;
  for (int b = 0; b < 16; ++b) seeds.push_back(100 + b);
  env.reset(seeds);
  const torch::Tensor c = env.cost();
  EXPECT_LT(c.select(2, 0).max().item<float>(), 0.0f);  // no agent collision at the start
  for (int b = 0; b < 16; ++b) {
    const WheelScene s = env.task<WheelTask>(b).scene();
    const V2 u(std::cos(s.angle), std::sin(s.angle));
    for (const auto& p : s.agents) {
      const float t = std::clamp(p.dot(u), -1.0f, 1.0f);
      EXPECT_GT((p - t * u).norm(), 0.03f + 0.025f) << "env " << b;
      EXPECT_LE(p.cwiseAbs().maxCoeff(), 1.2f);
    }
  }
}

TEST(ContactEnvs, EveryTaskAppliesTheSolverStoppingOfItsPhysics) {
  expect_solver_stopping_applied<Transport, TransportTask, TransportConfig>();
  expect_solver_stopping_applied<ReverseTransport, ReverseTransportTask, ReverseTransportConfig>();
  expect_solver_stopping_applied<Wheel, WheelTask, WheelConfig>();
}

}  // namespace
}  // namespace smarl::envs::contact
