// DGPPO's Vh ablation: fitting Vh on the training rollout instead of a deterministic one collects
// no extra episodes and changes only the Vh step of an update. The equivariant actor option.
#include "algos/dgppo/dgppo.h"

#include <gtest/gtest.h>

#include "algos/hcbfcrpo/hcbfcrpo.h"
#include "core/errors.h"
#include "core/rng.h"
#include "envs/lidar/lidar_envs.h"
#include "tests/testing/constant_constraint_value.h"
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

// DGPPO's update wiring, with V_h ≡ c (tests/testing/constant_constraint_value.h), its Vh targets
// from the training rollout the test holds (vh_rollout "stochastic"), λ = 1, one epoch and one
// minibatch, so every figure the first step logs follows from the rollout's costs alone:
//  - the Vh targets are the full-length dec-OCP backups on the raw h (one component):
//    G(T) = c, G(t) = max(h_t, (1−γ)·h_t + γ·G(t+1)); Vh/loss_Vh = ½·mean over (t, b, i) of (c − G)²;
//  - ḣ = (c − c)/dt + α·c = α·c at every step. With c = 0.05, ḣ + eps = 0.51 > 0: no step is safe
//    (safe_data 0), the task advantage is masked away and PPO gets A = −w·0.51 everywhere, so at
//    ratio 1 the surrogate −mean(A) is w·0.51 = 1.02 (w = 2); with c = −0.05 every step is safe
//    (safe_data 1), the CBF term is 0 and A = −Â_l, normalised per env over time: the surrogate
//    averages to 0. (policy/loss is the surrogate minus coef_ent·entropy.)
TEST(Dgppo, UpdateFeedsVhItsBackupsAndPpoTheMaskedCbfAdvantage) {
  for (const double c : {0.05, -0.05}) {
    SCOPED_TRACE("c = " + std::to_string(c));
    testing::CountingEnv env(2, 2, 8);
    DgppoConfig config = tiny_config("stochastic");
    config.common.use_rnn = false;
    config.common.epoch_ppo = 1;
    config.common.gae_lambda = 1.0;
    config.cbf_weight = 2.0;
    const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
    Dgppo algo(config, context);
    testing::set_constraint_value_to(algo, c, 1);
    const Rollout rollout = algo.collect(env, {1, 2});
    const auto row = algo.update(rollout, 0, env);

    const auto g = testing::full_length_backups(rollout.costs, c, config.common.gamma);  // [T,B,N]
    const double squares = (c - g).pow(2).sum().item<double>();
    const auto count = static_cast<double>(g.numel());
    EXPECT_NEAR(row.get("Vh/loss_Vh"), 0.5 * squares / count, 1e-6);
    const double surrogate = row.get("policy/loss") + config.common.coef_ent * row.get("policy/entropy");
    if (c > 0) {
      EXPECT_EQ(row.get("eval/safe_data"), 0.0);
      EXPECT_NEAR(surrogate, 2.0 * (config.alpha * c + config.cbf_eps), 1e-4);
    } else {
      EXPECT_EQ(row.get("eval/safe_data"), 1.0);
      EXPECT_NEAR(surrogate, 0.0, 1e-4);
    }
  }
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
