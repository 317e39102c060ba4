// DGPPO's Vh ablation: fitting Vh on the training rollout instead of a deterministic one collects
// no extra episodes and changes only the Vh step of an update. The equivariant actor option.
#include "algos/dgppo/dgppo.h"

#include <gtest/gtest.h>

#include "algos/hcbfcrpo/hcbfcrpo.h"
#include "core/errors.h"
#include "core/rng.h"
#include "envs/lidar/lidar_envs.h"
#include "tests/testing/counting_env.h"

namespace smarl::algos {
namespace {

DgppoConfig tiny_config(const std::string& vh_rollout) {
  DgppoConfig config;
  config.common.batch_size = 16;  // 2 envs x T 8: one minibatch
  config.common.rnn_step = 4;
  config.vh_rollout = vh_rollout;
  return config;
}

TEST(Dgppo, VhOnTheTrainingRolloutCollectsNoEpisodeAndChangesOnlyTheVhStep) {
  testing::CountingEnv env(2, 2, 8);
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  Dgppo deterministic(tiny_config("deterministic"), context);
  Dgppo stochastic(tiny_config("stochastic"), context);
  const Rollout rollout = deterministic.collect(env, {1, 2});
  ASSERT_EQ(env.resets(), 1);

  const auto det_row = deterministic.update(rollout, 0, env);
  EXPECT_EQ(env.resets(), 2);  // the deterministic rollout's fresh episodes
  EXPECT_TRUE(det_row.has("time/det_rollout"));
  const auto sto_row = stochastic.update(rollout, 0, env);
  EXPECT_EQ(env.resets(), 2);  // none
  EXPECT_FALSE(sto_row.has("time/det_rollout"));

  // Same initial networks and data: the value and policy steps agree, the Vh targets do not.
  EXPECT_EQ(sto_row.get("Vl/loss"), det_row.get("Vl/loss"));
  EXPECT_EQ(sto_row.get("policy/loss"), det_row.get("policy/loss"));
  EXPECT_EQ(sto_row.get("eval/safe_data"), det_row.get("eval/safe_data"));
  EXPECT_NE(sto_row.get("Vh/loss_Vh"), det_row.get("Vh/loss_Vh"));
  EXPECT_TRUE(std::isfinite(sto_row.get("Vh/loss_Vh")));
}

TEST(Dgppo, TheHandCraftedCbfRefusesAVhRolloutChoice) {
  testing::CountingEnv env(2, 2, 8);
  try {
    Hcbfcrpo(tiny_config("stochastic"), AlgoContext{env.spec(), 10, 4, torch::kCPU, 2});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.vh_rollout");
  }
}

// The equivariant actor takes the env's symmetry from the context: an env without one is a
// configuration error, and on LidarSpread the trained actor's deterministic actions at a scene
// and at its rotation are exact negatives, recurrent state included.
TEST(Dgppo, EquivariantActorUsesTheEnvsSymmetry) {
  DgppoConfig config = tiny_config("deterministic");
  config.common.equivariant_actor = true;
  testing::CountingEnv counting(2, 2, 8);
  try {
    Dgppo(config, AlgoContext{counting.spec(), 10, 4, torch::kCPU, 2});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.equivariant_actor");
  }
  envs::lidar::LidarConfig lidar;
  lidar.num_agents = 3;
  lidar.max_steps = 8;
  envs::lidar::LidarSpread env(lidar, envs::EnvBuildOptions{2, 1});
  Dgppo dgppo(config, AlgoContext{env.spec(), 10, 4, torch::kCPU, 2});
  const auto row = dgppo.update(dgppo.collect(env, {1, 2}), 0, env);
  EXPECT_TRUE(std::isfinite(row.get("policy/loss")));
  auto policy = dgppo.eval_policy(false, core::make_torch_generator(1));
  const auto& reflection = *env.spec().point_reflection;
  auto graph = env.reset({3, 4});
  auto state = dgppo.initial_state(2, 3), reflected_state = state;
  for (int t = 0; t < 3; ++t) {
    const auto a = policy(graph, state), b = policy(reflection.apply(graph), reflected_state);
    EXPECT_LT((a.action + b.action).abs().max().item<float>(), 1e-6) << t;
    EXPECT_GT(a.action.abs().max().item<float>(), 1e-4f);
    state = a.rnn_state;
    reflected_state = b.rnn_state;
    graph = env.step(a.action).graph;
  }
}

}  // namespace
}  // namespace smarl::algos
