// DGPPO's update wiring checked by hand (Vh's targets and inputs, the mask and CBF term), its Vh
// ablation (fitting Vh on the training rollout collects no extra episodes and changes only the Vh
// step of an update), and the equivariant actor option.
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

// A CountingEnv whose episodes start from seed mod 16 (x_0 = (seed mod 16)/10 + i), so that the
// deterministic rollout's derived 64-bit seeds give costs of the training rollout's size.
class SmallSeedEnv : public testing::CountingEnv {
 public:
  using CountingEnv::CountingEnv;
  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override {
    std::vector<uint64_t> small(seeds.size());
    for (size_t b = 0; b < seeds.size(); ++b) small[b] = seeds[b] % 16;
    return CountingEnv::reset(small);
  }
};

// ½·mean over (t, b, i) of (prediction − G)², predictions [T,B,N,1] or a number, G [T,B,N].
double half_mean_square(const torch::Tensor& prediction, const torch::Tensor& g) {
  const auto p = prediction.dim() == 4 ? prediction.select(3, 0).to(torch::kFloat64) : prediction;
  return 0.5 * (p - g).pow(2).mean().item<double>();
}

// With vh_rollout "deterministic" the Vh targets come from a rollout of its own: fresh episodes
// from the seeds derive_seed(run seed, "det_rollout", n), one per env and counted over updates,
// driven by the pre-update policy's deterministic action tanh(μ). The test replays that rollout
// itself (the evaluation policy, stepped by hand) and, with V_h ≡ c and λ = 1, computes the
// backups of its costs: the logged Vh loss is theirs, not the training rollout's.
TEST(Dgppo, VhTargetsComeFromTheDeterministicRolloutOfThePreUpdatePolicy) {
  const double c = 0.05;
  SmallSeedEnv env(2, 2, 8);
  DgppoConfig config = tiny_config("deterministic");
  config.common.use_rnn = false;
  config.common.epoch_ppo = 1;
  config.common.gae_lambda = 1.0;
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  Dgppo algo(config, context);
  testing::set_constraint_value_to(algo, c, 1);
  const Rollout rollout = algo.collect(env, {1, 2});

  // The replay, before the update changes the policy.
  SmallSeedEnv replay_env(2, 2, 8);
  const std::vector<uint64_t> det_seeds = {core::derive_seed(4, "det_rollout", 0),
                                           core::derive_seed(4, "det_rollout", 1)};
  auto policy = algo.eval_policy(false, torch::Generator());
  auto graph = replay_env.reset(det_seeds);
  auto state = algo.initial_state(2, 2);
  std::vector<torch::Tensor> costs;
  for (int t = 0; t < 8; ++t) {
    const auto step = policy(graph, state);
    auto result = replay_env.step(step.action);
    costs.push_back(result.cost);  // h(x_t), [B,N,1]
    graph = result.graph;
    state = step.rnn_state;
  }
  const auto det_costs = torch::stack(costs);  // [T,B,N,1]
  ASSERT_GT((det_costs - rollout.costs).abs().max().item<double>(), 0.1);  // the two differ

  const auto row = algo.update(rollout, 0, env);
  const double gamma = config.common.gamma;
  const auto det_g = testing::full_length_backups(det_costs, c, gamma);
  const double expected = half_mean_square(torch::tensor(c, torch::kFloat64), det_g);
  const double training = half_mean_square(torch::tensor(c, torch::kFloat64),
                                           testing::full_length_backups(rollout.costs, c, gamma));
  EXPECT_NEAR(row.get("Vh/loss_Vh"), expected, 1e-6 * std::max(1.0, expected));
  EXPECT_GT(std::abs(expected - training), 1e-2);  // the check tells the two rollouts apart

  // One reset for the deterministic rollout (its episodes), beside the training rollout's.
  EXPECT_EQ(env.resets(), 2);
}

// With the actor's RNN on, Vh at x_t reads the actor's carry at t (layer 0, carry 0 of the state
// the rollout stores; spec §1.7), and its bootstrap at x_T reads the actor's state update on x_T
// from the state stored at T−1. The test feeds Vh those inputs itself and, with λ = 1 (the targets
// depend on V_h only through V_h(x_T)), computes the loss the first Vh step must log. A carry of
// zeros gives a clearly different loss, so a Vh fed no carry (or another step's) fails.
TEST(Dgppo, VhReadsTheActorsCarryAtEveryStepAndAtTheBootstrap) {
  testing::CountingEnv env(2, 2, 8);
  DgppoConfig config = tiny_config("stochastic");
  config.common.use_rnn = true;
  config.common.epoch_ppo = 1;
  config.common.gae_lambda = 1.0;
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  Dgppo algo(config, context);
  const Rollout rollout = algo.collect(env, {1, 2});
  const int64_t T = rollout.steps, B = rollout.num_envs;

  torch::Tensor predictions, zero_carry_predictions, g, zero_carry_g;
  {
    torch::NoGradGuard no_grad;
    auto& vh = algo.constraint_value_net();
    const auto carry_of = [](const torch::Tensor& state) {  // [...,N,L,C,W] -> [...,N,W]
      return state.select(-3, 0).select(-2, 0);
    };
    const auto states = rollout.rnn_states;  // [T,B,N,L,C,W]
    ASSERT_GT(carry_of(states[T - 1]).abs().max().item<double>(), 1e-3);  // the carry is not zero
    const auto carries = carry_of(states).flatten(0, 1);  // [T·B,N,W]
    predictions = vh->forward_with_carry(rollout.graphs, carries).value.view({T, B, 2, 1});
    zero_carry_predictions =
        vh->forward_with_carry(rollout.graphs, torch::zeros_like(carries)).value.view({T, B, 2, 1});
    const auto final_state = algo.actor()->next_state(rollout.final_graph, states[T - 1]);
    const auto final_value = vh->forward_with_carry(rollout.final_graph, carry_of(final_state)).value;
    const auto zero_final =
        vh->forward_with_carry(rollout.final_graph, torch::zeros_like(carry_of(final_state))).value;
    g = testing::full_length_backups(rollout.costs, final_value.select(2, 0), config.common.gamma);
    zero_carry_g = testing::full_length_backups(rollout.costs, zero_final.select(2, 0), config.common.gamma);
  }
  const double expected = half_mean_square(predictions, g);
  const double without_carry = half_mean_square(zero_carry_predictions, zero_carry_g);
  ASSERT_GT(std::abs(expected - without_carry), 1e-3 * expected);

  const auto row = algo.update(rollout, 0, env);
  EXPECT_NEAR(row.get("Vh/loss_Vh"), expected, 1e-5 * expected);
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
