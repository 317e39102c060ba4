// The out-of-tree plugin template's own logic (tools/plugin_template/), compiled into this binary:
// the PID controller and the episode cost on hand-worked numbers, the multiplier the trainer's
// update() logs, and the LidarSwap geometry. (tests/install/ builds the same files out of tree.)
#include <cmath>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "algos/algo_registry.h"
#include "core/metrics.h"
#include "experiments/trainer.h"
#include "lidar_swap.h"
#include "pid_lagrangian.h"
#include "tests/testing/test_dir.h"

namespace smarl_plugin {
namespace {

namespace lidar = smarl::envs::lidar;

TEST(PluginTemplatePid, StepsFollowTheHandWorkedController) {
  PidLagrangianConfig config;
  config.cost_limit = 1.0;
  config.kp = 0.5;
  config.ki = 0.1;
  config.kd = 0.2;
  // J = 3: e = 2, I = 2, D = 3 - 0 = 3 -> λ = 0.5·2 + 0.1·2 + 0.2·3 = 1.8.
  PidState s = pid_step(PidState{}, 3.0, config);
  EXPECT_DOUBLE_EQ(s.integral, 2.0);
  EXPECT_DOUBLE_EQ(s.multiplier, 1.8);
  EXPECT_DOUBLE_EQ(s.previous_cost, 3.0);
  // J = 2: e = 1, I = 3, D = max(0, 2 - 3) = 0 -> λ = 0.5 + 0.3 = 0.8.
  s = pid_step(s, 2.0, config);
  EXPECT_DOUBLE_EQ(s.integral, 3.0);
  EXPECT_DOUBLE_EQ(s.multiplier, 0.8);
  // J = 0 (below the limit): e = -1, I = 2 -> λ = max(0, -0.5 + 0.2) = 0.
  s = pid_step(s, 0.0, config);
  EXPECT_DOUBLE_EQ(s.integral, 2.0);
  EXPECT_DOUBLE_EQ(s.multiplier, 0.0);
  // The integral never goes below zero.
  for (int k = 0; k < 4; ++k) s = pid_step(s, 0.0, config);
  EXPECT_DOUBLE_EQ(s.integral, 0.0);
}

TEST(PluginTemplatePid, EpisodeCostCountsUnsafeStepsPerAgent) {
  // costs [T=3, B=2, N=2, H=2]; an agent-step is unsafe when a component is > 0 (0 is safe).
  auto costs = torch::full({3, 2, 2, 2}, -0.5f);
  costs[0][0][0][0] = 0.1f;  // env 0, agent 0: steps 0 and 1 -> 2
  costs[1][0][0][1] = 0.2f;
  costs[2][0][1][0] = 0.0f;  // env 0, agent 1: only a zero -> 0
  costs[2][1][0][0] = 1.0f;  // env 1, agent 0: step 2, both components -> 1
  costs[2][1][0][1] = 1.0f;
  for (int t = 0; t < 3; ++t) costs[t][1][1][1] = 0.3f;  // env 1, agent 1: 3
  EXPECT_DOUBLE_EQ(episode_cost(costs), (2 + 0 + 1 + 3) / 4.0);
}

TEST(PluginTemplatePid, TrainedUpdateLogsTheControllersMultiplier) {
  smarl::Registries registries = smarl::experiments::make_builtin_registries();
  registries.algos.add("pid_lagrangian",
                       smarl::algos::make_algo_entry<PidLagrangianConfig, PidLagrangian>("t"));
  const auto dir = smarl::testing::fresh_test_dir("smarl_plugin_template");
  // Cost limit 0 with kp = 0.5, ki = 0.25, kd = 0.125: after the first iteration I = J and
  // D = J, so λ = (0.5 + 0.25 + 0.125)·J = 0.875·J; after the second I = J1 + J2 and
  // D = max(0, J2 − J1).
  smarl::core::Json doc = smarl::core::Json::parse(R"({
    "name": "pid",
    "env": {"id": "LidarSpread", "num_agents": 3, "num_obstacles": 3, "max_steps": 16,
            "area_size": 0.6},
    "algo": {"id": "pid_lagrangian", "batch_size": 32, "rnn_step": 8, "cost_limit": 0.0,
             "kp": 0.5, "ki": 0.25, "kd": 0.125},
    "train": {"iterations": 2, "num_envs": 4, "eval_every": 2, "eval_episodes": 2,
              "save_every": 2, "seed": 1, "num_threads": 1}})");
  doc["train"]["runs_dir"] = (dir / "runs").string();
  std::ostringstream log;
  const auto result = smarl::experiments::train(
      smarl::experiments::parse_experiment(doc, registries), registries,
      smarl::experiments::TrainOptions{"", false}, log);
  std::vector<smarl::core::MetricsRow> rows;  // the iterations' rows (not the evaluation's)
  for (const auto& row : smarl::core::read_jsonl_metrics(result.run_dir + "/metrics.jsonl")) {
    if (row.has("pid/episode_cost")) rows.push_back(row);
  }
  ASSERT_EQ(rows.size(), 2u);
  const double j1 = rows[0].get("pid/episode_cost");
  const double j2 = rows[1].get("pid/episode_cost");
  // A crowded 0.6 x 0.6 arena: random agents are unsafe in some steps; J counts whole steps of
  // 12 agents (4 envs x 3), so it is a multiple of 1/12.
  EXPECT_GT(j1, 0.0);
  EXPECT_NEAR(j1 * 12, std::round(j1 * 12), 1e-9);
  EXPECT_NEAR(rows[0].get("pid/lambda"), 0.875 * j1, 1e-12);
  EXPECT_NEAR(rows[1].get("pid/integral"), j1 + j2, 1e-12);
  EXPECT_NEAR(rows[1].get("pid/lambda"),
              0.5 * j2 + 0.25 * (j1 + j2) + 0.125 * std::max(0.0, j2 - j1), 1e-12);
}

TEST(PluginTemplateLidarSwap, AgentsStartOnTheCircleWithTheirGoalsOpposite) {
  lidar::LidarConfig config;
  config.num_agents = 5;
  config.num_obstacles = 2;
  LidarSwap env(config, smarl::envs::EnvBuildOptions{3, 1});
  env.reset({1, 2, 3});
  const float a = 1.5f, c = 0.75f, r = 0.6f;  // area 1.5, circle radius 0.4·A
  for (int b = 0; b < 3; ++b) {
    const auto& scene = env.scene(b);
    ASSERT_EQ(scene.goals.size(), 5u);
    float previous_angle = 0.0f;
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector2f p(scene.agents[4 * i], scene.agents[4 * i + 1]);
      EXPECT_NEAR((p - Eigen::Vector2f(c, c)).norm(), r, 1e-5f);
      EXPECT_NEAR((p + scene.goals[i] - Eigen::Vector2f(a, a)).norm(), 0.0f, 1e-5f);  // opposite
      EXPECT_EQ(scene.agents[4 * i + 2], 0.0f);
      const float angle = std::atan2(p.y() - c, p.x() - c);
      if (i > 0) {  // evenly spaced: 72° between neighbours
        const float step = std::remainder(angle - previous_angle, 2.0f * 3.14159265f);
        EXPECT_NEAR(step, 2.0f * 3.14159265f / 5, 1e-4f);
      }
      previous_angle = angle;
    }
    ASSERT_EQ(scene.obstacles.size(), 2u);
    for (const auto& o : scene.obstacles) {
      EXPECT_GE(o.center.x(), a / 3);
      EXPECT_LT(o.center.x(), 2 * a / 3);
      EXPECT_GE(o.center.y(), a / 3);
      EXPECT_LT(o.center.y(), 2 * a / 3);
    }
  }
  // Episodes differ by their rotation.
  EXPECT_NE(env.scene(0).agents[0], env.scene(1).agents[0]);
}

TEST(PluginTemplateLidarSwap, TooManyAgentsForTheCircleIsAConfigError) {
  lidar::LidarConfig config;
  config.num_agents = 40;  // 2·0.6·sin(π/40) = 0.094 < 2.2 r = 0.11
  EXPECT_THROW(LidarSwap(config, smarl::envs::EnvBuildOptions{1, 1}), smarl::core::ConfigError);
  config.num_agents = 30;  // 0.125 >= 0.11
  EXPECT_NO_THROW(LidarSwap(config, smarl::envs::EnvBuildOptions{1, 1}));
}

}  // namespace
}  // namespace smarl_plugin
