// Hand-computed numbers of the MPE envs: one step of the dynamics, the graph's rows and slots,
// every reward and cost component on hand-built scenes (formation circle, line spacing for several
// N, corridor walls, the connectivity rule), reset invariants, infeasible configurations, and the
// slots of a 512-agent scene against brute force, and the 180° rotation symmetry the square-arena
// tasks declare.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>

#include "core/errors.h"
#include "envs/mpe/mpe_envs.h"
#include "envs/mpe/mpe_sampling.h"
#include "envs/neighbor_grid.h"
#include "tests/testing/rotation_symmetry.h"
#include "tests/testing/same_graph.h"

namespace smarl::envs::mpe {
namespace {

using V2 = Eigen::Vector2f;
const EnvBuildOptions kOne{1, 1};

MpeConfig config_with(int agents, int obstacles) {
  MpeConfig c;
  c.num_agents = agents;
  c.num_obstacles = obstacles;
  return c;
}

MpeScene scene_of(const std::vector<std::array<float, 4>>& agents, std::vector<V2> goals,
                  std::vector<V2> obstacles) {
  MpeScene s;
  for (const auto& a : agents) s.agents.insert(s.agents.end(), a.begin(), a.end());
  s.goals = std::move(goals);
  s.obstacles = std::move(obstacles);
  return s;
}

torch::Tensor actions_of(const std::vector<float>& values, int agents) {
  return torch::tensor(values).reshape({1, agents, 2});
}

float reward_of_zero_action(MpeVecEnv& env) {
  const int n = env.spec().num_agents;
  return env.step(torch::zeros({1, n, 2})).reward[0].item<float>();
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(MpeSpec, DimensionsOfEveryEnvWithThreeAgents) {
  // V = N + G + n_obs and K = Ka + Kg + Ko with Ka = N - 1 (spec §14, without the pad node).
  const MpeTarget target(config_with(3, 3), kOne);
  EXPECT_EQ(target.spec().num_nodes, 9);
  EXPECT_EQ(target.spec().num_slots, 2 + 1 + 3);
  const MpeSpread spread(config_with(3, 3), kOne);
  EXPECT_EQ(spread.spec().num_nodes, 9);
  EXPECT_EQ(spread.spec().num_slots, 2 + 3 + 3);
  const MpeFormation formation(MpeFormationConfig{}, kOne);
  EXPECT_EQ(formation.spec().num_nodes, 7);
  EXPECT_EQ(formation.spec().num_slots, 2 + 1 + 3);
  const MpeLine line(config_with(3, 3), kOne);
  EXPECT_EQ(line.spec().num_nodes, 8);
  EXPECT_EQ(line.spec().num_slots, 2 + 2 + 3);
  const MpeCorridor corridor(MpeCorridorConfig{}, kOne);
  EXPECT_EQ(corridor.spec().num_nodes, 8);
  EXPECT_EQ(corridor.spec().num_slots, 2 + 3 + 2);
  const MpeConnectSpread connect(MpeConnectSpreadConfig{}, kOne);
  EXPECT_EQ(connect.spec().num_nodes, 7);
  EXPECT_EQ(connect.spec().num_slots, 2 + 3 + 1);
  EXPECT_EQ(connect.spec().num_costs, 3);
  EXPECT_EQ(connect.spec().cost_names,
            (std::vector<std::string>{"agent collisions", "obs collisions", "connectivity"}));
  for (const MpeVecEnv* env :
       std::vector<const MpeVecEnv*>{&target, &spread, &formation, &line, &corridor}) {
    EXPECT_EQ(env->spec().num_costs, 2) << env->spec().id;
    EXPECT_EQ(env->spec().node_dim, 7);
    EXPECT_EQ(env->spec().edge_dim, 4);
    EXPECT_EQ(env->spec().action_dim, 2);
    EXPECT_EQ(env->spec().max_steps, 128);
    EXPECT_FLOAT_EQ(env->spec().dt, 0.03f);
  }
  // Defaults of the reference's PARAMS.
  EXPECT_FLOAT_EQ(target.params().area_size, 1.5f);
  EXPECT_FLOAT_EQ(target.params().obstacle_radius, 0.05f);
  EXPECT_FLOAT_EQ(corridor.params().area_size, 1.0f);
  EXPECT_FLOAT_EQ(corridor.params().obstacle_radius, 0.2f);  // (1 - 0.2) / 4
  EXPECT_FLOAT_EQ(connect.params().obstacle_radius, 0.25f);
  EXPECT_FLOAT_EQ(connect.params().connect_radius, 0.45f);
  // full_observation: R_c = 10 x the default area.
  MpeConfig full = config_with(3, 3);
  full.full_observation = true;
  EXPECT_FLOAT_EQ(MpeSpread(full, kOne).params().comm_radius, 15.0f);
  MpeCorridorConfig full_corridor;
  full_corridor.full_observation = true;
  EXPECT_FLOAT_EQ(MpeCorridor(full_corridor, kOne).params().comm_radius, 10.0f);
}

TEST(MpeDynamics, DoubleIntegratorStepByHand) {
  MpeSpread env(config_with(2, 1), kOne);
  env.set_scene(0, scene_of({{0.5f, 0.6f, 0.8f, -0.2f}, {1.49f, 0.01f, 0.9f, -0.9f}},
                            {V2(1, 1), V2(0.2f, 1.2f)}, {V2(1.3f, 1.3f)}));
  // Agent 1's action is out of range and clipped to (1, 1).
  const StepResult r = env.step(actions_of({0.5f, -1.0f, 3.0f, 2.0f}, 2));
  const auto x = r.graph.nodes[0];
  // p' = p + v dt; v' = v + 10 u dt clipped to |v| <= 1 (not 0.5 as in Lidar); p in [0, 1.5].
  EXPECT_NEAR(x[0][0].item<float>(), 0.5f + 0.8f * 0.03f, 1e-7f);
  EXPECT_NEAR(x[0][1].item<float>(), 0.6f - 0.2f * 0.03f, 1e-7f);
  EXPECT_NEAR(x[0][2].item<float>(), 0.95f, 1e-6f);
  EXPECT_NEAR(x[0][3].item<float>(), -0.5f, 1e-6f);
  EXPECT_EQ(x[1][0].item<float>(), 1.5f);  // 1.49 + 0.027 sticks at the wall
  EXPECT_EQ(x[1][1].item<float>(), 0.0f);  // 0.01 - 0.027 sticks at the wall
  EXPECT_EQ(x[1][2].item<float>(), 1.0f);  // 0.9 + 0.3 clipped
  EXPECT_NEAR(x[1][3].item<float>(), -0.6f, 1e-6f);
}

TEST(MpeDynamics, CorridorAndConnectSpreadClipYAtTwiceTheArena) {
  // Q24: state_lim allows y up to 2A in Corridor and ConnectSpread, A elsewhere.
  const std::array<float, 4> up{0.5f, 0.99f, 0.0f, 1.0f}, top{0.3f, 1.99f, 0.0f, 1.0f};
  MpeCorridor corridor(MpeCorridorConfig{}, kOne);
  corridor.set_scene(
      0, scene_of({up, top, {0.8f, 0.1f, 0, 0}}, {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)},
                  {V2(0.2f, 0.5f), V2(0.8f, 0.5f)}));
  const auto c = corridor.step(torch::zeros({1, 3, 2})).graph.nodes[0];
  EXPECT_NEAR(c[0][1].item<float>(), 1.02f, 1e-6f);
  EXPECT_EQ(c[1][1].item<float>(), 2.0f);
  MpeSpread spread(config_with(3, 0), kOne);
  spread.set_scene(0, scene_of({up, {0.3f, 1.49f, 0.0f, 1.0f}, {0.8f, 0.1f, 0, 0}},
                               {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)}, {}));
  EXPECT_EQ(spread.step(torch::zeros({1, 3, 2})).graph.nodes[0][1][1].item<float>(), 1.5f);
}

TEST(MpeGoalDistance, TargetGivesEachAgentsDistanceToItsOwnGoalSpreadNone) {
  MpeTarget env(config_with(2, 0), kOne);
  env.set_scene(0, scene_of({{0.2f, 0.3f, 0, 0}, {1.0f, 1.0f, 0, 0}},
                            {V2(0.5f, 0.7f), V2(1.0f, 1.0f)}, {}));  // 0.3, 0.4 off: 0.5
  const torch::Tensor d = env.agent_goal_distance();
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_NEAR(d[0][0].item<float>(), 0.5f, 1e-6f);
  EXPECT_EQ(d[0][1].item<float>(), 0.0f);
  MpeSpread spread(config_with(2, 0), kOne);
  EXPECT_FALSE(spread.agent_goal_distance().defined());
}

TEST(MpeSpeed, EachAgentsPlanarSpeed) {
  MpeTarget env(config_with(2, 0), kOne);
  env.set_scene(0, scene_of({{0.2f, 0.3f, -0.6f, 0.8f}, {1.0f, 1.0f, 0, 0}},
                            {V2(0.5f, 0.7f), V2(1.0f, 1.0f)}, {}));
  const torch::Tensor v = env.agent_speed();
  ASSERT_EQ(v.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_NEAR(v[0][0].item<float>(), 1.0f, 1e-6f);
  EXPECT_EQ(v[0][1].item<float>(), 0.0f);
}

TEST(MpeGraph, NodeRowsSlotsAndEdgeFeatures) {
  // Agents 0 and 1 are 0.3 apart, agent 2 is far; obstacle 0 is 0.4 from agent 0, obstacle 1 far.
  MpeTarget env(config_with(3, 2), kOne);
  env.set_scene(0, scene_of({{0.5f, 0.5f, 0.1f, -0.2f}, {0.8f, 0.5f, 0, 0}, {1.4f, 1.4f, 0, 0}},
                            {V2(0.2f, 1.0f), V2(1.0f, 0.2f), V2(1.2f, 1.2f)},
                            {V2(0.5f, 0.9f), V2(1.4f, 0.1f)}));
  const core::GraphBatch g = env.graph();
  // V = 3 + 3 + 2; K = 2 agent slots + 1 goal slot + 2 obstacle slots.
  ASSERT_EQ(g.nodes.size(1), 8);
  ASSERT_EQ(g.senders.size(2), 5);
  const auto nodes = g.nodes[0];
  // [x, y, vx, vy, obstacle, goal, agent].
  EXPECT_TRUE(torch::allclose(nodes[0], torch::tensor({0.5f, 0.5f, 0.1f, -0.2f, 0.f, 0.f, 1.f})));
  EXPECT_TRUE(torch::allclose(nodes[3], torch::tensor({0.2f, 1.0f, 0.f, 0.f, 0.f, 1.f, 0.f})));
  EXPECT_TRUE(torch::allclose(nodes[6], torch::tensor({0.5f, 0.9f, 0.f, 0.f, 1.f, 0.f, 0.f})));
  EXPECT_EQ(g.node_type[0][3].item<int64_t>(), static_cast<int64_t>(core::NodeType::kGoal));
  EXPECT_EQ(g.node_type[0][6].item<int64_t>(), static_cast<int64_t>(core::NodeType::kObstacle));
  // Agent 0: slot 0 = agent 1 (0.3 < R_c), slot 1 masked (agent 2 is beyond R_c).
  EXPECT_TRUE(g.mask[0][0][0].item<bool>());
  EXPECT_EQ(g.senders[0][0][0].item<int64_t>(), 1);
  EXPECT_TRUE(torch::allclose(g.edges[0][0][0], torch::tensor({-0.3f, 0.0f, 0.1f, -0.2f})));
  EXPECT_FALSE(g.mask[0][0][1].item<bool>());
  EXPECT_EQ(g.senders[0][0][1].item<int64_t>(), 0);
  // Slot 2: its own goal, always on, [p - g, v].
  EXPECT_TRUE(g.mask[0][0][2].item<bool>());
  EXPECT_EQ(g.senders[0][0][2].item<int64_t>(), 3);
  EXPECT_TRUE(torch::allclose(g.edges[0][0][2], torch::tensor({0.3f, -0.5f, 0.1f, -0.2f})));
  EXPECT_EQ(g.senders[0][1][2].item<int64_t>(), 4);  // agent 1's goal is node 4
  // Slots 3, 4: obstacles in index order; 0.4 < R_c is on, obstacle 1 (0.98 away) masked.
  EXPECT_TRUE(g.mask[0][0][3].item<bool>());
  EXPECT_EQ(g.senders[0][0][3].item<int64_t>(), 6);
  EXPECT_TRUE(torch::allclose(g.edges[0][0][3], torch::tensor({0.0f, -0.4f, 0.1f, -0.2f})));
  EXPECT_FALSE(g.mask[0][0][4].item<bool>());
  EXPECT_EQ(g.senders[0][0][4].item<int64_t>(), 7);
  EXPECT_EQ(g.edges[0][0][4].abs().sum().item<float>(), 0.0f);
  EXPECT_NO_THROW(g.validate());
}

TEST(MpeGraph, CorridorObstaclesAreAlwaysVisible) {
  MpeCorridor env(MpeCorridorConfig{}, kOne);
  env.set_scene(0, scene_of({{0.5f, 0.05f, 0, 0}, {0.1f, 0.1f, 0, 0}, {0.9f, 0.1f, 0, 0}},
                            {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)},
                            {V2(0.2f, 0.5f), V2(0.8f, 0.5f)}));
  const core::GraphBatch g = env.graph();
  // Agent 0 is 0.54 from both disc centres (beyond R_c = 0.5) and still sees them.
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(g.mask[0][0][5 + k].item<bool>());
    EXPECT_EQ(g.senders[0][0][5 + k].item<int64_t>(), 6 + k);
  }
  EXPECT_TRUE(torch::allclose(g.edges[0][0][5], torch::tensor({0.3f, -0.45f, 0.0f, 0.0f})));
  // Goal slots: every goal in index order, always on.
  for (int t = 0; t < 3; ++t) {
    EXPECT_TRUE(g.mask[0][0][2 + t].item<bool>());
    EXPECT_EQ(g.senders[0][0][2 + t].item<int64_t>(), 3 + t);
  }
}

// A scene and the same scene moved by (0.6, 0.4): without absolute positions (our option,
// docs/deviations.md) the graphs are the same before and after a step and the node position
// columns are 0; with them (the reference) they are not.
TEST(MpeGraph, WithoutAbsolutePositionsTheGraphIsTheSameWhereverTheSceneIs) {
  MpeConfig config = config_with(3, 2);
  config.area_size = 3.0;
  const MpeScene scene =
      scene_of({{0.5f, 0.6f, 0.1f, 0.0f}, {0.8f, 0.7f, 0.0f, 0.2f}, {1.15f, 0.45f, -0.1f, 0.0f}},
               {V2(0.6f, 1.2f), V2(1.3f, 1.0f), V2(0.3f, 0.3f)}, {V2(0.75f, 0.9f), V2(1.3f, 0.6f)});
  MpeScene moved = scene;
  for (size_t i = 0; i < moved.agents.size(); i += 4) {
    moved.agents[i] += 0.6f;
    moved.agents[i + 1] += 0.4f;
  }
  for (auto& g : moved.goals) g += V2(0.6f, 0.4f);
  for (auto& o : moved.obstacles) o += V2(0.6f, 0.4f);
  const auto actions = actions_of({0.3f, -0.2f, 0.1f, 0.4f, -0.5f, 0.2f}, 3);
  using testing::same_graph;

  config.absolute_positions = false;
  MpeSpread here(config, kOne), there(config, kOne);
  here.set_scene(0, scene);
  there.set_scene(0, moved);
  const core::GraphBatch before = here.graph();
  EXPECT_TRUE(same_graph(before, there.graph()));
  EXPECT_EQ(here.graph().nodes.select(2, 0).abs().max().item<float>(), 0.0f);
  EXPECT_EQ(here.graph().nodes.select(2, 1).abs().max().item<float>(), 0.0f);
  const StepResult a = here.step(actions), b = there.step(actions);
  EXPECT_TRUE(same_graph(a.graph, b.graph));
  EXPECT_FLOAT_EQ(a.reward.item<float>(), b.reward.item<float>());
  EXPECT_TRUE(torch::allclose(a.cost, b.cost, 0.0, 1e-5));

  config.absolute_positions = true;
  MpeSpread absolute_here(config, kOne), absolute_there(config, kOne);
  absolute_here.set_scene(0, scene);
  absolute_there.set_scene(0, moved);
  EXPECT_FALSE(same_graph(absolute_here.graph(), absolute_there.graph()));
  EXPECT_TRUE(torch::allclose(absolute_here.graph().edges, before.edges));  // only the nodes differ
}

TEST(MpeCost, AgentAndObstacleComponentsByHand) {
  MpeSpread env(config_with(3, 2), EnvBuildOptions{2, 1});
  // Agents 0 and 1 are hypot(0.06, 0.02) = 0.0632 apart; obstacle 0 is 0.08 from agent 0 and
  // hypot(0.06, 0.1) = 0.1166 from agent 1; agent 2 is 0.3 from obstacle 1 and 0.84 from agent 1.
  env.set_scene(0, scene_of({{0.5f, 0.5f, 0, 0}, {0.56f, 0.52f, 0, 0}, {1.4f, 0.5f, 0, 0}},
                            {V2(0.2f, 1.2f), V2(0.5f, 1.2f), V2(0.8f, 1.2f)},
                            {V2(0.5f, 0.42f), V2(1.4f, 0.8f)}));
  const torch::Tensor c = env.cost();
  // h_agent = 2r - 0.0632 = 0.0368 -> +0.5; h_obs = r + R_o - 0.08 = 0.02 -> +0.5.
  const float pair = std::hypot(0.06f, 0.02f);
  EXPECT_NEAR(c[0][0][0].item<float>(), 0.1f - pair + 0.5f, 1e-6f);
  EXPECT_NEAR(c[0][1][0].item<float>(), 0.1f - pair + 0.5f, 1e-6f);
  EXPECT_NEAR(c[0][0][0].item<float>(), 0.53675f, 1e-5f);
  EXPECT_NEAR(c[0][0][1].item<float>(), 0.52f, 1e-6f);
  // Agent 1: h_obs = 0.1 - 0.1166 = -0.0166 -> -0.5166.
  EXPECT_NEAR(c[0][1][1].item<float>(), -0.51662f, 1e-5f);
  // Agent 2: h_agent = 0.1 - 0.84 -> clipped at -1; h_obs = 0.1 - 0.3 = -0.2 -> -0.7.
  EXPECT_EQ(c[0][2][0].item<float>(), -1.0f);
  EXPECT_NEAR(c[0][2][1].item<float>(), -0.7f, 1e-6f);
  // The step reports exactly this pre-step cost.
  EXPECT_TRUE(torch::equal(env.step(torch::zeros({2, 3, 2})).cost[0], c[0]));
}

TEST(MpeCost, BaseMarginIsClippedOnlyFromBelow) {
  // Q20: an agent at the centre of a disc of radius 1 has h_obs = r + R_o = 1.05 -> 1.55.
  MpeConfig config = config_with(2, 1);
  config.obstacle_radius = 1.0;
  MpeSpread env(config, kOne);
  env.set_scene(0, scene_of({{0.75f, 0.75f, 0, 0}, {0.2f, 0.2f, 0, 0}},
                            {V2(0.2f, 1.2f), V2(1.2f, 1.2f)}, {V2(0.75f, 0.75f)}));
  EXPECT_NEAR(env.cost()[0][0][1].item<float>(), 1.55f, 1e-6f);
}

TEST(MpeCost, TargetWithoutObstaclesSteps) {
  // Q06: the reference crashes here. Without obstacles h_obs = 0 -> -0.5.
  MpeTarget env(config_with(2, 0), kOne);
  env.reset({3});
  const StepResult r = env.step(torch::zeros({1, 2, 2}));
  EXPECT_EQ(r.cost[0][0][1].item<float>(), -0.5f);
  EXPECT_EQ(r.cost[0][1][1].item<float>(), -0.5f);
  EXPECT_EQ(r.graph.senders.size(2), 2);  // one agent slot, one goal slot
}

TEST(MpeCost, CorridorWallsByHand) {
  // The discs of radius 0.2 at (0.2, 0.5) and (0.8, 0.5) leave the gap x in (0.4, 0.6).
  MpeCorridor env(MpeCorridorConfig{}, kOne);
  env.set_scene(0, scene_of({{0.5f, 0.5f, 0, 0}, {0.43f, 0.7f, 0, 0}, {0.5f, 0.1f, 0, 0}},
                            {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)},
                            {V2(0.2f, 0.5f), V2(0.8f, 0.5f)}));
  const torch::Tensor c = env.cost();
  // Gap centre: 0.3 from both: h = 0.25 - 0.3 = -0.05 -> -0.55.
  EXPECT_NEAR(c[0][0][1].item<float>(), -0.55f, 1e-6f);
  // (0.43, 0.7): hypot(0.23, 0.2) = 0.30480 from the left disc: h = -0.05480 -> -0.55480.
  EXPECT_NEAR(c[0][1][1].item<float>(), 0.25f - std::hypot(0.23f, 0.2f) - 0.5f, 1e-6f);
  // (0.5, 0.1): hypot(0.3, 0.4) = 0.5: h = -0.25 -> -0.75.
  EXPECT_NEAR(c[0][2][1].item<float>(), -0.75f, 1e-6f);
  // Touching the left wall: (0.44, 0.5) is 0.24 from its centre: h = 0.01 -> 0.51.
  env.set_scene(0, scene_of({{0.44f, 0.5f, 0, 0}, {0.43f, 0.7f, 0, 0}, {0.5f, 0.1f, 0, 0}},
                            {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)},
                            {V2(0.2f, 0.5f), V2(0.8f, 0.5f)}));
  EXPECT_NEAR(env.cost()[0][0][1].item<float>(), 0.51f, 1e-6f);
}

TEST(MpeCost, ConnectivityIsTheWidestNearestNeighbourGap) {
  MpeConnectSpread env(MpeConnectSpreadConfig{}, kOne);
  const std::vector<V2> goals{V2(0.2f, 0.9f), V2(0.5f, 0.9f), V2(0.8f, 0.9f)};
  const std::vector<V2> disc{V2(0.5f, 0.5f)};
  // Nearest neighbours 0.3, 0.3, 0.4: h_conn = 0.4 - 0.45 = -0.05 -> -0.55 for every agent.
  env.set_scene(
      0, scene_of({{0.2f, 0.1f, 0, 0}, {0.5f, 0.1f, 0, 0}, {0.9f, 0.1f, 0, 0}}, goals, disc));
  torch::Tensor c = env.cost();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(c[0][i][2].item<float>(), -0.55f, 1e-6f);
  // Agent 1 is 0.4 from the disc centre: h_obs = r + R_o - 0.4 = -0.1 -> -0.6.
  EXPECT_NEAR(c[0][1][1].item<float>(), -0.6f, 1e-6f);
  // Agent 2 moves to x = 1: its nearest neighbour is 0.5 away: h_conn = 0.05 -> 0.55 for all.
  env.set_scene(
      0, scene_of({{0.2f, 0.1f, 0, 0}, {0.5f, 0.1f, 0, 0}, {1.0f, 0.1f, 0, 0}}, goals, disc));
  c = env.cost();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(c[0][i][2].item<float>(), 0.55f, 1e-6f);
  // Agent 1 at (0.5, 0.24) is 0.26 from the disc centre: h_obs = 0.04 -> 0.54; the widest
  // nearest-neighbour gap is hypot(0.3, 0.14) = 0.3311: h_conn = -0.1189 -> -0.6189.
  env.set_scene(
      0, scene_of({{0.2f, 0.1f, 0, 0}, {0.5f, 0.24f, 0, 0}, {0.8f, 0.1f, 0, 0}}, goals, disc));
  c = env.cost();
  EXPECT_NEAR(c[0][1][1].item<float>(), 0.54f, 1e-6f);
  EXPECT_NEAR(c[0][0][2].item<float>(), std::hypot(0.3f, 0.14f) - 0.45f - 0.5f, 1e-6f);
  // Far apart: every nearest neighbour is 1.0 away: h_conn = 0.55 -> 1.05, clipped to 1 in
  // ConnectSpread (the other components stay at -1).
  env.set_scene(
      0, scene_of({{0.0f, 0.0f, 0, 0}, {1.0f, 0.0f, 0, 0}, {0.0f, 1.0f, 0, 0}}, goals, disc));
  c = env.cost();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c[0][i][2].item<float>(), 1.0f);
  EXPECT_EQ(c[0][0][0].item<float>(), -1.0f);
}

TEST(MpeCost, ConnectivityIsANearestNeighbourRuleNotGraphConnectivity) {
  // Q09: two pairs 0.6 apart count as connected (each agent has a neighbour 0.1 or 0.12 away).
  MpeConnectSpreadConfig config;
  config.num_agents = 4;
  MpeConnectSpread env(config, kOne);
  env.set_scene(
      0,
      scene_of({{0.1f, 0.1f, 0, 0}, {0.2f, 0.1f, 0, 0}, {0.8f, 0.1f, 0, 0}, {0.92f, 0.1f, 0, 0}},
               {V2(0.2f, 0.9f), V2(0.4f, 0.9f), V2(0.6f, 0.9f), V2(0.8f, 0.9f)}, {V2(0.5f, 0.5f)}));
  const torch::Tensor c = env.cost();
  // h_conn = 0.12 - 0.45 = -0.33 -> -0.83 for every agent.
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(c[0][i][2].item<float>(), -0.83f, 1e-6f);
  // h_agent = 2r - 0.1 = 0 exactly (0.2f - 0.1f == 0.1f), which counts as safe; 2r - 0.12 -> -0.52.
  EXPECT_EQ(c[0][0][0].item<float>(), -0.5f);
  EXPECT_NEAR(c[0][3][0].item<float>(), -0.52f, 1e-6f);
}

TEST(MpeReward, AssignedAndCoverageByHand) {
  {
    MpeTarget env(config_with(2, 1), kOne);
    env.set_scene(0, scene_of({{0.5f, 0.5f, 0, 0}, {1.0f, 1.0f, 0, 0}},
                              {V2(0.8f, 0.9f), V2(1.0f, 1.005f)}, {V2(1.4f, 0.1f)}));
    // d = (0.5, 0.005); one of two beyond 0.01; mean |u|^2 = (0.5 + 1) / 2.
    const float want = -0.01f * (0.505f / 2) - 0.001f * 0.5f - 0.0001f * 0.75f;
    EXPECT_NEAR(env.step(actions_of({0.5f, 0.5f, 0.0f, -1.0f}, 2)).reward[0].item<float>(), want,
                1e-7f);
  }
  {
    MpeSpread env(config_with(2, 1), kOne);
    env.set_scene(0, scene_of({{0.5f, 0.5f, 0, 0}, {1.0f, 1.0f, 0, 0}},
                              {V2(0.5f, 0.8f), V2(0.6f, 0.5f)}, {V2(1.4f, 0.1f)}));
    // Both goals are nearest to agent 0: d = (0.3, 0.1).
    EXPECT_NEAR(reward_of_zero_action(env), -0.01f * 0.2f - 0.001f, 1e-7f);
  }
  {
    MpeCorridor env(MpeCorridorConfig{}, kOne);
    env.set_scene(0, scene_of({{0.1f, 0.9f, 0, 0}, {0.5f, 0.8f, 0, 0}, {0.5f, 0.1f, 0, 0}},
                              {V2(0.1f, 0.9f), V2(0.5f, 0.9f), V2(0.9f, 0.9f)},
                              {V2(0.2f, 0.5f), V2(0.8f, 0.5f)}));
    // d = (0, 0.1, hypot(0.4, 0.1)); two of three beyond 0.01.
    const float want = -0.01f * ((0.1f + std::hypot(0.4f, 0.1f)) / 3) - 0.001f * (2.0f / 3);
    EXPECT_NEAR(reward_of_zero_action(env), want, 1e-7f);
  }
}

TEST(MpeReward, FormationPointsLieOnTheCircle) {
  MpeFormationConfig config;
  config.num_agents = 4;
  MpeFormation env(config, kOne);
  env.set_scene(
      0,
      scene_of(
          {{1.25f, 0.75f, 0, 0}, {0.75f, 1.25f, 0, 0}, {0.25f, 0.75f, 0, 0}, {0.75f, 0.35f, 0, 0}},
          {V2(0.75f, 0.75f)}, {V2(0.2f, 0.2f), V2(1.3f, 0.2f), V2(0.2f, 1.3f)}));
  // R = 0.5, angles 0, 90, 180, 270 degrees, the first along +x.
  const auto& t = env.targets(0);
  ASSERT_EQ(t.size(), 4u);
  const std::vector<V2> want{V2(1.25f, 0.75f), V2(0.75f, 1.25f), V2(0.25f, 0.75f),
                             V2(0.75f, 0.25f)};
  for (int m = 0; m < 4; ++m) EXPECT_LT((t[m] - want[m]).norm(), 1e-6f) << m;
  // Three agents on their points, the fourth 0.1 off: d = (0, 0, 0, 0.1).
  EXPECT_NEAR(reward_of_zero_action(env), -0.01f * 0.025f - 0.001f * 0.25f, 1e-7f);
  EXPECT_EQ(env.graph().node_type[0][4].item<int64_t>(),
            static_cast<int64_t>(core::NodeType::kLandmark));

  // A radius of 0.3 with three agents: 120 degrees apart.
  MpeFormationConfig small;
  small.formation_radius = 0.3;
  MpeFormation three(small, kOne);
  three.set_scene(
      0, scene_of({{0.1f, 0.1f, 0, 0}, {0.3f, 0.1f, 0, 0}, {0.5f, 0.1f, 0, 0}}, {V2(0.75f, 0.75f)},
                  {V2(0.2f, 1.3f), V2(1.3f, 0.2f), V2(1.3f, 1.3f)}));
  const auto& u = three.targets(0);
  EXPECT_NEAR(u[0].x(), 1.05f, 1e-6f);
  EXPECT_NEAR(u[0].y(), 0.75f, 1e-6f);
  EXPECT_NEAR(u[1].x(), 0.6f, 1e-6f);
  EXPECT_NEAR(u[1].y(), 0.75f + 0.3f * std::sqrt(3.0f) / 2, 1e-6f);
  EXPECT_NEAR(u[2].x(), 0.6f, 1e-6f);
  EXPECT_NEAR(u[2].y(), 0.75f - 0.3f * std::sqrt(3.0f) / 2, 1e-6f);
}

TEST(MpeReward, LineSpacingForSeveralAgentCounts) {
  // Landmarks (0.2, 0.2) and (1.2, 0.2), 1.0 apart: N <= 3 takes the N interior points of N + 1
  // equal parts, N > 3 takes N points including both ends.
  const std::vector<std::vector<float>> want_x{
      {0.7f},
      {0.2f + 1.0f / 3, 0.2f + 2.0f / 3},
      {0.45f, 0.7f, 0.95f},
      {0.2f, 0.2f + 1.0f / 3, 0.2f + 2.0f / 3, 1.2f},
      {0.2f, 0.45f, 0.7f, 0.95f, 1.2f},
  };
  for (int n = 1; n <= 5; ++n) {
    MpeLine env(config_with(n, 1), kOne);
    std::vector<std::array<float, 4>> agents;
    for (int i = 0; i < n; ++i) agents.push_back({0.1f + 0.2f * i, 1.0f, 0, 0});
    env.set_scene(0, scene_of(agents, {V2(0.2f, 0.2f), V2(1.2f, 0.2f)}, {V2(1.4f, 1.4f)}));
    const auto& t = env.targets(0);
    ASSERT_EQ(static_cast<int>(t.size()), n);
    for (int m = 0; m < n; ++m) {
      EXPECT_NEAR(t[m].x(), want_x[n - 1][m], 1e-6f) << "n " << n << " point " << m;
      EXPECT_NEAR(t[m].y(), 0.2f, 1e-6f);
    }
  }
  // N = 3: agents at (0.45, 0.3), (0.7, 0.2), (1.2, 0.2): d = (0.1, 0, 0.25).
  MpeLine env(config_with(3, 1), kOne);
  env.set_scene(0, scene_of({{0.45f, 0.3f, 0, 0}, {0.7f, 0.2f, 0, 0}, {1.2f, 0.2f, 0, 0}},
                            {V2(0.2f, 0.2f), V2(1.2f, 0.2f)}, {V2(1.4f, 1.4f)}));
  EXPECT_NEAR(reward_of_zero_action(env), -0.01f * (0.35f / 3) - 0.001f * (2.0f / 3), 1e-7f);
}

// eval/goal_rate: a reward point counts as reached when an agent is within dist2goal = 0.01.
TEST(MpeGoalRate, SpreadCountsCoveredGoalsAndTargetCountsAgentsOnTheirOwnGoal) {
  const std::vector<V2> goals{V2(0.3f, 0.3f), V2(0.8f, 0.3f), V2(1.2f, 1.2f)};
  // Agent 0 on goal 1 (0.006 off), agent 1 0.0095 from goal 0 (just inside), agent 2 0.011 from
  // goal 2 (just outside).
  const auto scene = scene_of({{0.806f, 0.3f, 0, 0}, {0.3095f, 0.3f, 0, 0}, {1.2f, 1.211f, 0, 0}},
                              goals, {V2(0.1f, 1.4f)});
  MpeSpread spread(config_with(3, 1), kOne);
  spread.set_scene(0, scene);
  EXPECT_DOUBLE_EQ(spread.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 2.0 / 3);  // goals 0 and 1 covered
  // The same positions with assigned goals: agents 0 and 1 sit on each other's goal.
  MpeTarget target(config_with(3, 1), kOne);
  target.set_scene(0, scene);
  EXPECT_DOUBLE_EQ(target.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 0.0);
  target.set_scene(0, scene_of({{0.3f, 0.3f, 0, 0}, {0.8f, 0.309f, 0, 0}, {1.2f, 1.211f, 0, 0}},
                               goals, {V2(0.1f, 1.4f)}));
  EXPECT_DOUBLE_EQ(target.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 2.0 / 3);
}

TEST(MpeGoalRate, FormationCountsItsCirclePoints) {
  MpeFormationConfig config;
  config.num_agents = 4;
  MpeFormation env(config, kOne);
  // Landmark (0.75, 0.75), R = 0.5: points (1.25, 0.75), (0.75, 1.25), (0.25, 0.75), (0.75, 0.25).
  // Agents 0.005 from the first, on the second, 0.012 from the third, 0.1 from the fourth: 2 of 4.
  env.set_scene(0, scene_of({{1.25f, 0.755f, 0, 0},
                             {0.75f, 1.25f, 0, 0},
                             {0.238f, 0.75f, 0, 0},
                             {0.75f, 0.35f, 0, 0}},
                            {V2(0.75f, 0.75f)}, {V2(0.2f, 0.2f), V2(1.3f, 0.2f), V2(0.2f, 1.3f)}));
  EXPECT_DOUBLE_EQ(env.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 0.5);
  // The landmark itself is no goal: an agent on it covers nothing.
  env.set_scene(
      0,
      scene_of(
          {{0.75f, 0.75f, 0, 0}, {0.75f, 1.25f, 0, 0}, {0.25f, 0.75f, 0, 0}, {0.75f, 0.25f, 0, 0}},
          {V2(0.75f, 0.75f)}, {V2(0.2f, 0.2f), V2(1.3f, 0.2f), V2(0.2f, 1.3f)}));
  EXPECT_DOUBLE_EQ(env.goal_rate(envs::GoalRadius::kReward)[0].item<double>(), 0.75);
}

// Reset invariants over several seeds.
TEST(MpeReset, TargetAndSpreadPlaceObstaclesClearOfAgentsAndGoals) {
  MpeSpread env(config_with(8, 6), EnvBuildOptions{16, 1});
  std::vector<uint64_t> seeds;
  for (int b = 0; b < 16; ++b) seeds.push_back(50 + b);
  env.reset(seeds);
  for (int b = 0; b < 16; ++b) {
    const MpeScene& s = env.scene(b);
    for (const auto& o : s.obstacles) {
      EXPECT_GE(o.x(), 0.15f);
      EXPECT_LE(o.x(), 1.35f);
      EXPECT_GE(o.y(), 0.15f);
      EXPECT_LE(o.y(), 1.35f);
      for (int i = 0; i < 8; ++i) {
        EXPECT_GT((o - V2(s.agents[i * 4], s.agents[i * 4 + 1])).norm(), 0.1f);
        EXPECT_GT((o - s.goals[i]).norm(), 0.15f);
      }
    }
    for (int i = 0; i < 8; ++i) {
      EXPECT_EQ(s.agents[i * 4 + 2], 0.0f);
      for (int j = 0; j < i; ++j) {
        EXPECT_GT(
            (V2(s.agents[i * 4], s.agents[i * 4 + 1]) - V2(s.agents[j * 4], s.agents[j * 4 + 1]))
                .norm(),
            0.1f);
        EXPECT_GT((s.goals[i] - s.goals[j]).norm(), 0.1f);
      }
    }
  }
}

TEST(MpeReset, FormationLineCorridorAndConnectSpreadGeometry) {
  std::vector<uint64_t> seeds;
  for (int b = 0; b < 12; ++b) seeds.push_back(70 + b);
  const EnvBuildOptions batch{12, 2};
  MpeFormation formation(MpeFormationConfig{}, batch);
  formation.reset(seeds);
  MpeConfig line_config = config_with(5, 3);
  MpeLine line(line_config, batch);
  line.reset(seeds);
  MpeCorridor corridor(MpeCorridorConfig{}, batch);
  corridor.reset(seeds);
  MpeConnectSpread connect(MpeConnectSpreadConfig{}, batch);
  connect.reset(seeds);
  for (int b = 0; b < 12; ++b) {
    // Formation: landmark in [R + 2r, A - R - 2r)^2 = [0.6, 0.9)^2.
    const V2 l = formation.scene(b).goals[0];
    EXPECT_TRUE(l.x() >= 0.6f && l.x() < 0.9f && l.y() >= 0.6f && l.y() < 0.9f) << l.transpose();
    // Line, N = 5: landmarks at least m_d = 0.9 apart, landmark 0 in a border strip 0.9 wide.
    const V2 l0 = line.scene(b).goals[0], l1 = line.scene(b).goals[1];
    EXPECT_GE((l1 - l0).norm(), 0.9f);
    // The four strips (x < 0.9, y > 0.9), (x < 0.6, y < 0.9), (x > 0.6, y < 0.6), (x > 0.9,
    // y > 0.6) leave out only the centre square (0.6, 0.9)^2.
    EXPECT_FALSE(l0.x() > 0.6f && l0.x() < 0.9f && l0.y() > 0.6f && l0.y() < 0.9f)
        << l0.transpose();
    // Corridor: agents in [0, 1) x [0, 0.225), goals in [0, 1) x [0.775, 1), fixed discs.
    const MpeScene& c = corridor.scene(b);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(c.agents[i * 4 + 1], 0.225f);
      EXPECT_GE(c.goals[i].y(), 0.775f);
      EXPECT_LT(c.goals[i].y(), 1.0f);
    }
    EXPECT_EQ(c.obstacles[0], V2(0.2f, 0.5f));
    EXPECT_EQ(c.obstacles[1], V2(0.8f, 0.5f));
    // ConnectSpread: agents below 0.175, goals from 0.825, every nearest neighbour within 0.45,
    // the disc at (x, 0.5), x in [0.25, 0.75).
    const MpeScene& s = connect.scene(b);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(s.agents[i * 4 + 1], 0.175f);
      EXPECT_GE(s.goals[i].y(), 0.825f);
      float nearest = 1e9f, nearest_goal = 1e9f;
      for (int j = 0; j < 3; ++j) {
        if (j == i) continue;
        nearest = std::min(nearest, (V2(s.agents[i * 4], s.agents[i * 4 + 1]) -
                                     V2(s.agents[j * 4], s.agents[j * 4 + 1]))
                                        .norm());
        nearest_goal = std::min(nearest_goal, (s.goals[i] - s.goals[j]).norm());
      }
      EXPECT_LE(nearest, 0.45f);
      EXPECT_GT(nearest, 0.115f);
      EXPECT_LE(nearest_goal, 0.45f);
    }
    EXPECT_GE(s.obstacles[0].x(), 0.25f);
    EXPECT_LT(s.obstacles[0].x(), 0.75f);
    EXPECT_EQ(s.obstacles[0].y(), 0.5f);
    // A connected start has a connectivity cost below zero.
    EXPECT_LT(connect.cost()[b][0][2].item<float>(), 0.0f);
  }
}

TEST(MpeInfeasible, TooManyAgentsForTheAreaIsAConfigError) {
  // Groemer's bound for points 0.1 apart in [0, 1.5]^2: 2 (2.25) / (sqrt(3) 0.01) + 30 + 1 = 290.8.
  EXPECT_EQ(max_points_apart(1.5f, 1.5f, 0.1f), 290);
  // Corridor start strip [0, 1] x [0, 0.225]: 25.98 + 12.25 + 1 = 39.2.
  EXPECT_EQ(max_points_apart(1.0f, 0.225f, 0.1f), 39);
  try {
    MpeSpread env(config_with(1000, 3), kOne);
    FAIL() << "expected a ConfigError";
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "env.num_agents");
    EXPECT_NE(std::string(e.what()).find("at most 290 fit"), std::string::npos) << e.what();
  }
  MpeCorridorConfig corridor;
  corridor.num_agents = 40;
  EXPECT_THROW(MpeCorridor(corridor, kOne), core::ConfigError);
  MpeConnectSpreadConfig connect;
  connect.num_agents = 40;
  EXPECT_THROW(MpeConnectSpread(connect, kOne), core::ConfigError);
  MpeConfig line = config_with(8, 3);  // m_d = 1.8 > 1.5 (Q08)
  EXPECT_THROW(MpeLine(line, kOne), core::ConfigError);
  EXPECT_NO_THROW(MpeLine(config_with(7, 3), kOne));
  MpeFormationConfig formation;
  formation.formation_radius = 0.7;  // landmark box [0.8, 0.7) is empty
  EXPECT_THROW(MpeFormation(formation, kOne), core::ConfigError);
  formation = MpeFormationConfig{};
  formation.full_observation = true;  // Q07: the formation radius no longer follows R_c
  EXPECT_NO_THROW(MpeFormation(formation, kOne).reset({1}));
  MpeCorridorConfig wide;
  wide.corridor_width = 1.0;
  EXPECT_THROW(MpeCorridor(wide, kOne), core::ConfigError);
  MpeConnectSpreadConfig tight;
  tight.connect_radius = 0.1;  // agents start more than 2.3 r = 0.115 apart
  EXPECT_THROW(MpeConnectSpread(tight, kOne), core::ConfigError);
}

TEST(MpeInfeasible, UnluckyConfigurationsFailWithAnErrorInBoundedTime) {
  const auto start = std::chrono::steady_clock::now();
  // 30 agents pass the packing bound of the corridor strip (39) but random sequential placement
  // cannot fit them: the node sampler gives up after its restarts.
  MpeCorridorConfig corridor;
  corridor.num_agents = 30;
  MpeCorridor crowded(corridor, kOne);
  EXPECT_THROW(crowded.reset({1}), core::Error);
  // No obstacle of radius 2 fits clear of the agents in a 1.5 arena.
  MpeConfig huge = config_with(3, 1);
  huge.obstacle_radius = 2.0;
  MpeSpread blocked(huge, kOne);
  try {
    blocked.reset({1});
    FAIL() << "expected an Error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("could not place obstacle 0"), std::string::npos)
        << e.what();
  }
  // Starts are never connected when every agent must have a neighbour within 0.116 but all are
  // more than 0.115 apart: the outer rejection loop gives up.
  MpeConnectSpreadConfig connect;
  connect.connect_radius = 0.116;
  MpeConnectSpread unconnected(connect, kOne);
  try {
    unconnected.reset({1});
    FAIL() << "expected an Error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("no configuration"), std::string::npos) << e.what();
  }
  EXPECT_LT(seconds_since(start), 30.0);
}

TEST(MpeScale, SlotsOf512AgentsMatchBruteForce) {
  // The bench's scaling: area 1.5 sqrt(N / 8), 3 N / 8 obstacles.
  MpeConfig config = config_with(512, 192);
  config.area_size = 12.0;
  MpeSpread env(config, kOne);
  const core::GraphBatch g = env.reset({9});
  const EnvSpec& spec = env.spec();
  ASSERT_EQ(spec.num_slots, 16 + 17 + 16);
  const MpeScene& s = env.scene(0);
  std::vector<V2> agents;
  for (int i = 0; i < 512; ++i) agents.emplace_back(s.agents[i * 4], s.agents[i * 4 + 1]);
  std::vector<Neighbor> want;
  for (int i = 0; i < 512; i += 37) {
    brute_force_k_nearest(agents, agents[i], 16, 0.5f, i, want);
    for (int t = 0; t < 16; ++t) {
      const bool on = t < static_cast<int>(want.size());
      EXPECT_EQ(g.mask[0][i][t].item<bool>(), on);
      if (on) {
        EXPECT_EQ(g.senders[0][i][t].item<int64_t>(), want[t].index);
      }
    }
    brute_force_k_nearest(s.goals, agents[i], 17, 1e9f, -1, want);
    for (int t = 0; t < 17; ++t) {
      EXPECT_EQ(g.senders[0][i][16 + t].item<int64_t>(), 512 + want[t].index);
    }
    brute_force_k_nearest(s.obstacles, agents[i], 16, 0.5f, -1, want);
    for (int t = 0; t < 16; ++t) {
      const bool on = t < static_cast<int>(want.size());
      EXPECT_EQ(g.mask[0][i][33 + t].item<bool>(), on);
      if (on) {
        EXPECT_EQ(g.senders[0][i][33 + t].item<int64_t>(), 1024 + want[t].index);
      }
    }
  }
  // The obstacle cost uses the exact nearest disc, found through the grid.
  const torch::Tensor c = env.cost();
  for (int i = 0; i < 512; i += 37) {
    brute_force_k_nearest(s.obstacles, agents[i], 1, 1e9f, -1, want);
    const float h = 0.1f - want[0].distance;
    const float expected = std::max(h <= 0 ? h - 0.5f : h + 0.5f, -1.0f);
    EXPECT_FLOAT_EQ(c[0][i][1].item<float>(), expected) << i;
  }
}

namespace symmetry {

// The scene turned by 180° about the arena centre: positions p -> A - p, velocities negated.
MpeScene rotated(const MpeScene& s, float area) {
  MpeScene r = s;
  testing::rotate_agent_states(r.agents, area);
  for (auto& g : r.goals) g = V2(area, area) - g;
  for (auto& o : r.obstacles) o = V2(area, area) - o;
  return r;
}

// A scene and its rotation stepped side by side (tests/testing/rotation_symmetry.h).
template <class Env, class Config>
void check_rotation_symmetry(const Config& config, uint64_t seed) {
  const float area = static_cast<float>(config.area_size);
  Env original(config, kOne), turned(config, kOne);
  ASSERT_TRUE(original.spec().point_reflection.has_value()) << original.spec().id;
  original.reset({seed});
  MpeScene scene = original.scene(0);
  // An obstacle 0.2 from agent 0, so that its obstacle slots are in use.
  scene.obstacles[0] = V2(scene.agents[0] + 0.2f, scene.agents[1] - 0.05f);
  original.set_scene(0, scene);
  turned.set_scene(0, rotated(scene, area));
  const int obstacle_column = 4;
  EXPECT_GT(testing::expect_rotation_commutes(original, turned, original.graph(), turned.graph(),
                                              original.spec().num_nodes, obstacle_column, 40,
                                              seed),
            0)
      << original.spec().id;
}

TEST(MpeSymmetry, RotatedSceneHasTheReflectedGraphAndEvolvesAsItsReflection) {
  check_rotation_symmetry<MpeTarget>(config_with(3, 3), 11);
  check_rotation_symmetry<MpeSpread>(config_with(4, 2), 12);
  MpeFormationConfig formation;
  formation.num_agents = 4;
  check_rotation_symmetry<MpeFormation>(formation, 13);
  check_rotation_symmetry<MpeLine>(config_with(3, 3), 14);  // points at m / (N + 1)
  check_rotation_symmetry<MpeLine>(config_with(5, 3), 15);  // points at m / (N - 1)
}

TEST(MpeSymmetry, OnlySquareArenasWithSymmetricTargetsDeclareIt) {
  EXPECT_TRUE(MpeTarget(config_with(3, 3), kOne).spec().point_reflection.has_value());
  MpeFormationConfig odd;
  odd.num_agents = 3;  // the circle's points are not their own rotation
  EXPECT_FALSE(MpeFormation(odd, kOne).spec().point_reflection.has_value());
  EXPECT_FALSE(MpeCorridor(MpeCorridorConfig{}, kOne).spec().point_reflection.has_value());
  EXPECT_FALSE(
      MpeConnectSpread(MpeConnectSpreadConfig{}, kOne).spec().point_reflection.has_value());
}

}  // namespace symmetry

}  // namespace
}  // namespace smarl::envs::mpe
