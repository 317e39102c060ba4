// Hand-computed numbers of the LiDAR envs: one step of each dynamics model, rewards and both cost
// components on hand-built scenes, LiDAR slots, a scripted controller that reaches its goals, and
// the 180° rotation symmetry the double integrators declare.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "envs/lidar/lidar_envs.h"
#include "tests/testing/rotation_symmetry.h"
#include "tests/testing/same_graph.h"

namespace smarl::envs::lidar {
namespace {

using V2 = Eigen::Vector2f;
const EnvBuildOptions kOne{1, 1};

LidarConfig config_with(int agents, int obstacles) {
  LidarConfig c;
  c.num_agents = agents;
  c.num_obstacles = obstacles;
  return c;
}

LidarScene di_scene(const std::vector<std::array<float, 4>>& agents, std::vector<V2> goals,
                    std::vector<Rectangle> obstacles) {
  LidarScene s;
  for (const auto& a : agents) s.agents.insert(s.agents.end(), a.begin(), a.end());
  s.goals = goals;
  s.targets = goals;
  s.obstacles = std::move(obstacles);
  return s;
}

const Rectangle kFarBox{V2(1.4f, 1.4f), 0.1f, 0.1f, 0.0f};

torch::Tensor actions_of(const std::vector<float>& values, int agents) {
  return torch::tensor(values).reshape({1, agents, 2});
}

TEST(LidarDynamics, DoubleIntegratorStepByHand) {
  LidarTarget env(config_with(2, 1), kOne);
  env.set_scene(0, di_scene({{0.5f, 0.6f, 0.1f, -0.2f}, {1.499f, 0.0f, 0.5f, -0.4f}},
                            {V2(1, 1), V2(0.2f, 1.2f)}, {kFarBox}));
  // Agent 1's action is out of range and clipped to (1, 1).
  StepResult r = env.step(actions_of({0.5f, -1.0f, 3.0f, 2.0f}, 2));
  const auto nodes = r.graph.nodes[0];
  // p' = p + v dt; v' = v + 10 u dt, clipped to |v| <= 0.5 and p in [0, 1.5].
  EXPECT_NEAR(nodes[0][0].item<float>(), 0.5f + 0.1f * 0.03f, 1e-7f);
  EXPECT_NEAR(nodes[0][1].item<float>(), 0.6f - 0.2f * 0.03f, 1e-7f);
  EXPECT_NEAR(nodes[0][2].item<float>(), 0.1f + 10 * 0.5f * 0.03f, 1e-7f);
  EXPECT_NEAR(nodes[0][3].item<float>(), -0.2f - 10 * 1.0f * 0.03f, 1e-7f);
  EXPECT_EQ(nodes[1][0].item<float>(), 1.5f);  // 1.499 + 0.015 sticks at the wall
  EXPECT_EQ(nodes[1][1].item<float>(), 0.0f);  // 0 - 0.012 sticks at the wall
  EXPECT_EQ(nodes[1][2].item<float>(), 0.5f);  // 0.5 + 0.3 clipped
  EXPECT_NEAR(nodes[1][3].item<float>(), -0.1f, 1e-7f);
  // Agent row features: [x, y, vx, vy, hit, goal, agent].
  EXPECT_EQ(nodes[0][4].item<float>(), 0.0f);
  EXPECT_EQ(nodes[0][5].item<float>(), 0.0f);
  EXPECT_EQ(nodes[0][6].item<float>(), 1.0f);
  // The goal slot of agent 0 (after Ka = 1 agent slot) holds x_0 - [g_0, 0, 0].
  const auto goal_edge = r.graph.edges[0][0][1];
  EXPECT_NEAR(goal_edge[0].item<float>(), 0.503f - 1.0f, 1e-6f);
  EXPECT_NEAR(goal_edge[2].item<float>(), 0.25f, 1e-6f);
  EXPECT_EQ(r.graph.senders[0][0][1].item<int64_t>(), 2);
}

TEST(LidarDynamics, BicycleStepByHand) {
  LidarBicycleTarget env(config_with(1, 1), kOne);
  LidarScene s;
  s.agents = {0.5f, 0.5f, std::cos(0.3f), std::sin(0.3f), 0.2f};
  s.goals = s.targets = {V2(1, 1)};
  s.obstacles = {kFarBox};
  env.set_scene(0, s);
  StepResult r = env.step(actions_of({0.5f, 1.0f}, 1));
  const auto x = r.graph.nodes[0][0];
  // theta' = 0.3 + 10 v u0 dt = 0.33; x' = x + v cos(theta) dt; v' = v + 10 u1 dt = 0.5.
  EXPECT_NEAR(x[0].item<float>(), 0.5f + 0.2f * std::cos(0.3f) * 0.03f, 1e-6f);
  EXPECT_NEAR(x[1].item<float>(), 0.5f + 0.2f * std::sin(0.3f) * 0.03f, 1e-6f);
  EXPECT_NEAR(x[2].item<float>(), std::cos(0.33f), 1e-6f);
  EXPECT_NEAR(x[3].item<float>(), std::sin(0.33f), 1e-6f);
  EXPECT_NEAR(x[4].item<float>(), 0.5f, 1e-6f);
  EXPECT_EQ(x[7].item<float>(), 1.0f);  // node_dim 8: agent indicator in column 7
  // Edge features use [x, y, v cos, v sin]: the goal slot (no agent slots with N = 1).
  const auto e = r.graph.edges[0][0][0];
  EXPECT_NEAR(e[2].item<float>(), 0.5f * std::cos(0.33f), 1e-6f);
  EXPECT_NEAR(e[3].item<float>(), 0.5f * std::sin(0.33f), 1e-6f);
}

TEST(LidarCost, OverlappingAgentsAreUnsafeAndFarAgentsSafe) {
  LidarTarget env(config_with(2, 1), EnvBuildOptions{2, 1});
  env.set_scene(0, di_scene({{0.5f, 0.5f, 0, 0}, {0.55f, 0.5f, 0, 0}}, {V2(1, 1), V2(0.2f, 1.2f)},
                            {kFarBox}));
  env.set_scene(1, di_scene({{0.2f, 0.2f, 0, 0}, {1.2f, 0.2f, 0, 0}}, {V2(1, 1), V2(0.2f, 1.2f)},
                            {Rectangle{V2(0.7f, 1.3f), 0.1f, 0.1f, 0.3f}}));
  const torch::Tensor c = env.cost();
  // Overlap: h = 2r - 0.05 = 0.05 > 0, plus the 0.5 margin.
  EXPECT_NEAR(c[0][0][0].item<float>(), 0.55f, 1e-6f);
  EXPECT_NEAR(c[0][1][0].item<float>(), 0.55f, 1e-6f);
  EXPECT_GE(c[0][0][0].item<float>(), 0.5f);
  // No obstacle within LiDAR range: the sentinel hit gives the clipped -1.
  EXPECT_EQ(c[0][0][1].item<float>(), -1.0f);
  // 1.0 apart (beyond comm radius, no neighbour slot): clipped at -1.
  EXPECT_EQ(c[1][0][0].item<float>(), -1.0f);
  EXPECT_LE(c[1][1][1].item<float>(), -0.5f);
  // The step reports exactly this pre-step cost.
  StepResult r = env.step(torch::zeros({2, 2, 2}));
  EXPECT_TRUE(torch::equal(r.cost, c));
  // Agent-agent slots: masked when beyond R_c, with zero features and the receiver as sender.
  EXPECT_TRUE(r.graph.mask[0][0][0].item<bool>());
  EXPECT_EQ(r.graph.senders[0][0][0].item<int64_t>(), 1);
  EXPECT_NEAR(r.graph.edges[0][0][0][0].item<float>(), -0.05f, 1e-6f);
  EXPECT_FALSE(r.graph.mask[1][0][0].item<bool>());
  EXPECT_EQ(r.graph.senders[1][0][0].item<int64_t>(), 0);
  EXPECT_EQ(r.graph.edges[1][0][0].abs().sum().item<float>(), 0.0f);
}

TEST(LidarCost, AgentNearAndInsideAnObstacle) {
  // Agent 0 is 0.2 in front of a face (beam 16 points along +x); agent 1 sits inside a box.
  LidarSpread env(config_with(2, 2), kOne);
  env.set_scene(0,
                di_scene({{0.5f, 0.5f, 0, 0}, {1.2f, 1.2f, 0, 0}}, {V2(0.2f, 1.3f), V2(1.3f, 0.2f)},
                         {Rectangle{V2(0.8f, 0.5f), 0.2f, 0.2f, 0.0f},
                          Rectangle{V2(1.2f, 1.2f), 0.2f, 0.2f, 0.7f}}));
  const torch::Tensor c = env.cost();
  EXPECT_NEAR(c[0][0][1].item<float>(), 0.05f - 0.2f - 0.5f, 1e-6f);
  EXPECT_NEAR(c[0][1][1].item<float>(), 0.05f + 0.5f, 1e-6f);  // hit distance 0: h = r
  EXPECT_GE(c[0][1][1].item<float>(), 0.5f);
  const core::GraphBatch g = env.graph();
  // K = 1 agent slot + 2 goal slots + 8 LiDAR slots; V = 2 + 2 + 16.
  ASSERT_EQ(env.spec().num_slots, 11);
  ASSERT_EQ(env.spec().num_nodes, 20);
  // Agent 0's nearest hit: slot 3, node 4, at (0.7, 0.5), edge [p - H, 0, 0].
  EXPECT_TRUE(g.mask[0][0][3].item<bool>());
  EXPECT_EQ(g.senders[0][0][3].item<int64_t>(), 4);
  EXPECT_NEAR(g.edges[0][0][3][0].item<float>(), -0.2f, 1e-6f);
  EXPECT_NEAR(g.edges[0][0][3][1].item<float>(), 0.0f, 1e-6f);
  EXPECT_NEAR(g.nodes[0][4][0].item<float>(), 0.7f, 1e-6f);
  EXPECT_EQ(g.nodes[0][4][4].item<float>(), 1.0f);  // hit indicator
  EXPECT_EQ(g.node_type[0][4].item<int64_t>(), static_cast<int64_t>(core::NodeType::kLidarHit));
  // Agent 1 inside: all 8 hits active, at its own position, zero features.
  for (int m = 0; m < 8; ++m) {
    EXPECT_TRUE(g.mask[0][1][3 + m].item<bool>());
    EXPECT_EQ(g.edges[0][1][3 + m].abs().sum().item<float>(), 0.0f);
  }
  // Beams of agent 0 pointing away from the box miss: the hit node sits at the finite sentinel,
  // the slot is masked.
  int masked = 0;
  for (int m = 0; m < 8; ++m) {
    if (!g.mask[0][0][3 + m].item<bool>()) {
      ++masked;
      const float hx = g.nodes[0][4 + m][0].item<float>(), hy = g.nodes[0][4 + m][1].item<float>();
      EXPECT_TRUE(std::isfinite(hx) && std::isfinite(hy));
      EXPECT_GT(std::hypot(hx - 0.5f, hy - 0.5f), 1e5f);
    }
  }
  EXPECT_GT(masked, 0);
  // Goal slots of LidarSpread: every goal, in index order.
  EXPECT_EQ(g.senders[0][0][1].item<int64_t>(), 2);
  EXPECT_EQ(g.senders[0][0][2].item<int64_t>(), 3);
  EXPECT_TRUE(g.mask[0][0][2].item<bool>());
}

TEST(LidarReward, AssignedCoverageAndLineRewardsByHand) {
  {
    LidarTarget env(config_with(2, 1), kOne);
    env.set_scene(0, di_scene({{0.5f, 0.5f, 0, 0}, {1.0f, 1.0f, 0, 0}},
                              {V2(0.8f, 0.9f), V2(1.0f, 1.005f)}, {kFarBox}));
    // d = (0.5, 0.005); one of two beyond 0.01; mean |u|^2 = (0.5 + 1) / 2.
    const float want = -0.01f * (0.505f / 2) - 0.001f * 0.5f - 0.0001f * 0.75f;
    EXPECT_NEAR(env.step(actions_of({0.5f, 0.5f, 0.0f, -1.0f}, 2)).reward[0].item<float>(), want,
                1e-7f);
  }
  {
    LidarSpread env(config_with(2, 1), kOne);
    env.set_scene(0, di_scene({{0.5f, 0.5f, 0, 0}, {1.0f, 1.0f, 0, 0}},
                              {V2(0.5f, 0.8f), V2(0.6f, 0.5f)}, {kFarBox}));
    // Both goals are nearest to agent 0: d = (0.3, 0.1).
    EXPECT_NEAR(env.step(torch::zeros({1, 2, 2})).reward[0].item<float>(), -0.01f * 0.2f - 0.001f,
                1e-7f);
  }
  {
    LidarLineConfig config;
    config.num_agents = 3;
    config.num_obstacles = 1;
    LidarLine env(config, kOne);
    LidarScene s = di_scene({{0.2f, 0.3f, 0, 0}, {0.7f, 0.2f, 0, 0}, {1.2f, 0.6f, 0, 0}},
                            {V2(0.2f, 0.2f), V2(1.2f, 0.2f)}, {kFarBox});
    s.targets = {V2(0.2f, 0.2f), V2(0.7f, 0.2f), V2(1.2f, 0.2f)};
    env.set_scene(0, s);
    // Line points (0.2, 0.2), (0.7, 0.2), (1.2, 0.2): d = (0.1, 0, 0.4).
    const float want = -0.01f * (0.5f / 3) - 0.001f * (2.0f / 3);
    EXPECT_NEAR(env.step(torch::zeros({1, 3, 2})).reward[0].item<float>(), want, 1e-7f);
  }
}

// eval/goal_rate: a goal counts as reached when an agent is within dist2goal = 0.01 of it.
TEST(LidarGoalRate, SpreadCountsTheGoalsWithAnAgentWithinTheRadius) {
  LidarSpread env(config_with(3, 1), EnvBuildOptions{2, 1});
  const std::vector<V2> goals{V2(0.3f, 0.3f), V2(0.8f, 0.3f), V2(1.2f, 1.2f)};
  // Env 0: agent 0 is 0.005 from goal 0, agent 1 0.0095 from goal 1 (just inside), agent 2 0.011
  // from goal 2 (just outside): 2 of 3 goals covered.
  env.set_scene(0, di_scene({{0.305f, 0.3f, 0, 0}, {0.8f, 0.3095f, 0, 0}, {1.2f, 1.211f, 0, 0}},
                            goals, {kFarBox}));
  // Env 1: agents 0 and 1 both on goal 0 cover it once; agent 2 exactly on goal 2: 2 of 3.
  env.set_scene(1, di_scene({{0.3f, 0.3f, 0, 0}, {0.302f, 0.301f, 0, 0}, {1.2f, 1.2f, 0, 0}}, goals,
                            {kFarBox}));
  const torch::Tensor rate = env.goal_rate(envs::GoalRadius::kReward);
  ASSERT_EQ(rate.sizes(), torch::IntArrayRef({2}));
  EXPECT_EQ(rate.scalar_type(), torch::kFloat64);
  EXPECT_DOUBLE_EQ(rate[0].item<double>(), 2.0 / 3);
  EXPECT_DOUBLE_EQ(rate[1].item<double>(), 2.0 / 3);
  // Within the agent radius (0.05) env 0's three agents all cover their goals; in env 1 goal 1's
  // nearest agent is 0.498 away.
  const torch::Tensor covered = env.goal_rate(envs::GoalRadius::kAgent);
  EXPECT_DOUBLE_EQ(covered[0].item<double>(), 1.0);
  EXPECT_DOUBLE_EQ(covered[1].item<double>(), 2.0 / 3);
  // Agent 1 of env 1 moves onto goal 1: all three covered.
  env.set_scene(
      1, di_scene({{0.3f, 0.3f, 0, 0}, {0.8f, 0.3f, 0, 0}, {1.2f, 1.2f, 0, 0}}, goals, {kFarBox}));
  EXPECT_DOUBLE_EQ(env.goal_rate(envs::GoalRadius::kReward)[1].item<double>(), 1.0);
}

TEST(LidarGoalRate, TargetCountsTheAgentsOnTheirOwnGoal) {
  LidarTarget env(config_with(2, 1), EnvBuildOptions{2, 1});
  const std::vector<V2> goals{V2(0.5f, 0.5f), V2(1.0f, 1.0f)};
  // Env 0: each agent sits exactly on the other's goal: none on its own.
  env.set_scene(0, di_scene({{1.0f, 1.0f, 0, 0}, {0.5f, 0.5f, 0, 0}}, goals, {kFarBox}));
  // Env 1: agent 0 is 0.009 from its goal (inside), agent 1 0.011 from its goal (outside): 1 of 2.
  env.set_scene(1, di_scene({{0.5f, 0.509f, 0, 0}, {1.011f, 1.0f, 0, 0}}, goals, {kFarBox}));
  const torch::Tensor rate = env.goal_rate(envs::GoalRadius::kReward);
  EXPECT_DOUBLE_EQ(rate[0].item<double>(), 0.0);
  EXPECT_DOUBLE_EQ(rate[1].item<double>(), 0.5);
  // 0.009 and 0.011 are both within the agent radius 0.05; the swapped agents are 0.71 away.
  const torch::Tensor covered = env.goal_rate(envs::GoalRadius::kAgent);
  EXPECT_DOUBLE_EQ(covered[0].item<double>(), 0.0);
  EXPECT_DOUBLE_EQ(covered[1].item<double>(), 1.0);
}

TEST(LidarGoalDistance, TargetGivesEachAgentsDistanceToItsOwnGoalSpreadNone) {
  LidarTarget env(config_with(2, 1), EnvBuildOptions{2, 1});
  const std::vector<V2> goals{V2(0.5f, 0.5f), V2(1.0f, 1.0f)};
  // Env 0: the agents swapped (each 0.5 sqrt 2 from its own goal); env 1: a 3-4-5 triangle
  // (0.03, 0.04) off goal 0, and agent 1 on its goal.
  env.set_scene(0, di_scene({{1.0f, 1.0f, 0, 0}, {0.5f, 0.5f, 0, 0}}, goals, {kFarBox}));
  env.set_scene(1, di_scene({{0.53f, 0.54f, 0.2f, 0}, {1.0f, 1.0f, 0, 0}}, goals, {kFarBox}));
  const torch::Tensor d = env.agent_goal_distance();
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{2, 2}));
  EXPECT_NEAR(d[0][0].item<float>(), 0.5f * std::sqrt(2.0f), 1e-6f);
  EXPECT_NEAR(d[0][1].item<float>(), 0.5f * std::sqrt(2.0f), 1e-6f);
  EXPECT_NEAR(d[1][0].item<float>(), 0.05f, 1e-6f);
  EXPECT_EQ(d[1][1].item<float>(), 0.0f);
  // After a step the distances are those of the new positions: agent 0 moved 0.2 * 0.03 in x.
  env.step(torch::zeros({2, 2, 2}));
  EXPECT_NEAR(env.agent_goal_distance()[1][0].item<float>(), std::hypot(0.036f, 0.04f), 1e-6f);
  // Coverage tasks have no goal of an agent's own.
  LidarSpread spread(config_with(2, 1), kOne);
  EXPECT_FALSE(spread.agent_goal_distance().defined());
}

TEST(LidarSpeed, EachAgentsPlanarSpeedBeforeAndAfterAStep) {
  LidarTarget env(config_with(2, 1), EnvBuildOptions{1, 1});
  const std::vector<V2> goals{V2(0.5f, 0.5f), V2(1.0f, 1.0f)};
  // Agent 0 moves at (0.3, 0.4): speed 0.5; agent 1 is at rest.
  env.set_scene(0, di_scene({{0.2f, 0.2f, 0.3f, 0.4f}, {1.2f, 1.2f, 0, 0}}, goals, {kFarBox}));
  const torch::Tensor v = env.agent_speed();
  ASSERT_EQ(v.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_NEAR(v[0][0].item<float>(), 0.5f, 1e-6f);
  EXPECT_EQ(v[0][1].item<float>(), 0.0f);
  // Agent 1 accelerates at full action in y from rest: v_y = accel_gain 10 * 1 * dt 0.03 = 0.3;
  // agent 0 keeps its velocity under a zero action.
  auto actions = torch::zeros({1, 2, 2});
  actions[0][1][1] = 1.0f;
  env.step(actions);
  EXPECT_NEAR(env.agent_speed()[0][0].item<float>(), 0.5f, 1e-6f);
  EXPECT_NEAR(env.agent_speed()[0][1].item<float>(), 0.3f, 1e-6f);
}

TEST(LidarGoalRate, LineCoversItsDerivedPointsNotTheLandmarks) {
  LidarLineConfig config;
  config.num_agents = 3;
  config.num_obstacles = 1;
  LidarLine env(config, kOne);
  // Landmarks (0.2, 0.2) and (1.2, 0.2); line points (0.2, 0.2), (0.7, 0.2), (1.2, 0.2). Agents on
  // the first point, 0.004 from the middle one, and 0.1 from the last: 2 of 3.
  LidarScene s = di_scene({{0.2f, 0.2f, 0, 0}, {0.7f, 0.204f, 0, 0}, {1.2f, 0.3f, 0, 0}},
                          {V2(0.2f, 0.2f), V2(1.2f, 0.2f)}, {kFarBox});
  s.targets = {V2(0.2f, 0.2f), V2(0.7f, 0.2f), V2(1.2f, 0.2f)};
  env.set_scene(0, s);
  EXPECT_DOUBLE_EQ(env.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 2.0 / 3);
}

TEST(LidarTarget, ScriptedGoToGoalControllerReachesEveryGoal) {
  constexpr int kEnvs = 8, kAgents = 8;
  LidarTarget env(config_with(kAgents, 0), EnvBuildOptions{kEnvs, 2});
  std::vector<uint64_t> seeds;
  for (int b = 0; b < kEnvs; ++b) seeds.push_back(100 + b);
  core::GraphBatch g = env.reset(seeds);
  ASSERT_EQ(env.spec().num_nodes, 2 * kAgents);  // no LiDAR hit nodes without obstacles
  for (int t = 0; t < env.spec().max_steps; ++t) {
    const auto agents = g.nodes.narrow(1, 0, kAgents);
    const auto goals = g.nodes.narrow(1, kAgents, kAgents);
    const auto pos = agents.narrow(2, 0, 2), vel = agents.narrow(2, 2, 2);
    // Desired velocity 4 (g - p) within the speed limit, reached in one step when possible.
    const auto v_des = (4.0 * (goals.narrow(2, 0, 2) - pos)).clamp(-0.5, 0.5);
    g = env.step(((v_des - vel) / (10 * 0.03)).clamp(-1.0, 1.0)).graph;
  }
  const auto error = (g.nodes.narrow(1, 0, kAgents).narrow(2, 0, 2) -
                      g.nodes.narrow(1, kAgents, kAgents).narrow(2, 0, 2))
                         .norm(2, {2});
  EXPECT_LT(error.max().item<float>(), 0.05f);
}

namespace symmetry {

// The scene turned by 180° about the arena centre (A/2, A/2): positions p -> A - p, velocities
// negated, rectangles moved (a rectangle is symmetric about its own centre).
LidarScene rotated(const LidarScene& s, float area) {
  LidarScene r = s;
  testing::rotate_agent_states(r.agents, area);
  for (auto& g : r.goals) g = V2(area, area) - g;
  for (auto& t : r.targets) t = V2(area, area) - t;
  for (auto& o : r.obstacles) o.center = V2(area, area) - o.center;
  return r;
}

LidarScene shifted(const LidarScene& s, V2 d) {
  LidarScene r = s;
  for (size_t i = 0; i < r.agents.size(); i += 4) {
    r.agents[i] += d.x();
    r.agents[i + 1] += d.y();
  }
  for (auto& g : r.goals) g += d;
  for (auto& t : r.targets) t += d;
  for (auto& o : r.obstacles) o.center += d;
  return r;
}

// The graphs of a scene and of the same scene moved by (0.6, 0.4), side by side: without absolute
// positions (our option, docs/deviations.md) they are the same before and after a step, with
// reward and cost, and every node's position columns are 0; with them (the reference) the agent
// rows differ by the shift.
// env.goal_edge_clip reaches the LiDAR graph: agent 0's own goal 1.3·√2 ≈ 1.84 away gets the edge
// position part (−1.3, −1.3) scaled to norm 0.5, agent 1's 0.1 away keeps (−0.1, 0); the velocity
// part stays, and without the clip the edge is the plain difference.
TEST(LidarGraph, GoalEdgeClipScalesTheOwnGoalEdge) {
  const LidarScene scene = di_scene({{0.1f, 0.1f, 0.2f, -0.1f}, {0.5f, 0.5f, 0.0f, 0.3f}},
                                    {V2(1.4f, 1.4f), V2(0.6f, 0.5f)}, {kFarBox});
  for (const double clip : {0.0, 0.5}) {
    LidarConfig config = config_with(2, 1);
    config.goal_edge_clip = clip;
    LidarTarget env(config, kOne);
    env.set_scene(0, scene);
    const auto graph = env.graph();
    const int goal_slot = 1;                                       // after the one agent slot
    ASSERT_EQ(graph.senders[0][0][goal_slot].item<int64_t>(), 2);  // goal node of agent 0
    const auto e0 = graph.edges[0][0][goal_slot], e1 = graph.edges[0][1][goal_slot];
    const float a = clip > 0 ? -0.5f / std::sqrt(2.0f) : -1.3f;
    EXPECT_NEAR(e0[0].item<float>(), a, 1e-6f);
    EXPECT_NEAR(e0[1].item<float>(), a, 1e-6f);
    EXPECT_FLOAT_EQ(e0[2].item<float>(), 0.2f);
    EXPECT_FLOAT_EQ(e0[3].item<float>(), -0.1f);
    EXPECT_NEAR(e1[0].item<float>(), -0.1f, 1e-6f);
    EXPECT_NEAR(e1[1].item<float>(), 0.0f, 1e-6f);
    EXPECT_FLOAT_EQ(e1[3].item<float>(), 0.3f);
  }
}

TEST(LidarGraph, WithoutAbsolutePositionsTheGraphIsTheSameWhereverTheSceneIs) {
  LidarConfig config = config_with(3, 2);
  config.area_size = 3.0;
  const LidarScene scene =
      di_scene({{0.5f, 0.6f, 0.1f, 0.0f}, {0.8f, 0.7f, 0.0f, 0.2f}, {1.15f, 0.45f, -0.1f, 0.0f}},
               {V2(0.6f, 1.2f), V2(1.3f, 1.0f), V2(0.3f, 0.3f)},
               {Rectangle{V2(0.75f, 0.95f), 0.2f, 0.1f, 0.3f},
                Rectangle{V2(1.35f, 0.65f), 0.15f, 0.15f, 0.0f}});
  const V2 d(0.6f, 0.4f);
  const auto actions = actions_of({0.3f, -0.2f, 0.1f, 0.4f, -0.5f, 0.2f}, 3);

  config.absolute_positions = false;
  LidarSpread here(config, kOne), there(config, kOne);
  EXPECT_EQ(here.spec().point_reflection->node_offset[0], 0.0f);
  here.set_scene(0, scene);
  there.set_scene(0, shifted(scene, d));
  const auto before = here.graph();
  EXPECT_TRUE(testing::same_graph(before, there.graph()));
  EXPECT_TRUE(before.mask[0][0].slice(0, -8).any().item<bool>()) << "agent 0's LiDAR slots in use";
  EXPECT_EQ(before.nodes.select(2, 0).abs().max().item<float>(), 0.0f);
  EXPECT_EQ(before.nodes.select(2, 1).abs().max().item<float>(), 0.0f);
  const StepResult a = here.step(actions), b = there.step(actions);
  EXPECT_TRUE(testing::same_graph(a.graph, b.graph));
  EXPECT_FLOAT_EQ(a.reward.item<float>(), b.reward.item<float>());
  EXPECT_TRUE(torch::allclose(a.cost, b.cost, 0.0, 1e-5));

  config.absolute_positions = true;
  LidarSpread absolute_here(config, kOne), absolute_there(config, kOne);
  absolute_here.set_scene(0, scene);
  absolute_there.set_scene(0, shifted(scene, d));
  const auto difference = absolute_there.graph().nodes[0] - absolute_here.graph().nodes[0];
  for (int i = 0; i < 3 + 3; ++i) {  // agents and goals
    EXPECT_NEAR(difference[i][0].item<float>(), 0.6f, 1e-5f) << i;
    EXPECT_NEAR(difference[i][1].item<float>(), 0.4f, 1e-5f) << i;
  }
  EXPECT_FALSE(torch::allclose(absolute_here.graph().nodes, before.nodes));
  EXPECT_TRUE(torch::allclose(absolute_here.graph().edges, before.edges));  // only the nodes differ
}

// A scene and its rotation stepped side by side (tests/testing/rotation_symmetry.h).
template <class Env, class Config>
void check_rotation_symmetry(const Config& config, uint64_t seed) {
  const float area = static_cast<float>(config.area_size);
  Env original(config, kOne), turned(config, kOne);
  const auto& reflection = original.spec().point_reflection;
  ASSERT_TRUE(reflection.has_value());
  EXPECT_EQ(reflection->node_offset[0], area);
  original.reset({seed});
  LidarScene scene = original.scene(0);
  // An obstacle next to agent 0, so that its LiDAR slots are in use.
  scene.obstacles[0] =
      Rectangle{V2(scene.agents[0] + 0.22f, scene.agents[1] + 0.05f), 0.12f, 0.2f, 0.4f};
  original.set_scene(0, scene);
  turned.set_scene(0, rotated(scene, area));
  const int64_t agents_and_goals = config.num_agents + static_cast<int64_t>(scene.goals.size());
  const int hit_column = 4;
  EXPECT_GT(testing::expect_rotation_commutes(original, turned, original.graph(), turned.graph(),
                                              agents_and_goals, hit_column, 40, seed),
            0);
}

TEST(LidarSymmetry, RotatedSceneHasTheReflectedGraphAndEvolvesAsItsReflection) {
  LidarConfig spread = config_with(3, 3);
  check_rotation_symmetry<LidarSpread>(spread, 5);
  LidarConfig target = config_with(4, 2);
  target.area_size = 2.0;
  check_rotation_symmetry<LidarTarget>(target, 6);
  LidarLineConfig line;
  line.num_agents = 3;
  check_rotation_symmetry<LidarLine>(line, 7);
}

TEST(LidarSymmetry, OnlyDoubleIntegratorsWithAnEvenBeamCountDeclareIt) {
  EXPECT_TRUE(LidarSpread(config_with(3, 3), kOne).spec().point_reflection.has_value());
  EXPECT_FALSE(LidarBicycleTarget(config_with(3, 3), kOne).spec().point_reflection.has_value());
  LidarConfig odd = config_with(3, 3);
  odd.n_rays = 31;
  EXPECT_FALSE(LidarSpread(odd, kOne).spec().point_reflection.has_value());
}

}  // namespace symmetry

}  // namespace
}  // namespace smarl::envs::lidar
