// The baselines' advantages and updates on hand-built batches (values worked out by hand in the
// comments).
#include <gtest/gtest.h>

#include "algos/crpo/crpo.h"
#include "algos/dec_ocp_gae.h"
#include "algos/hcbfcrpo/hcbfcrpo.h"
#include "algos/informarl/informarl.h"
#include "algos/informarl_lagr/informarl_lagr.h"
#include "tests/testing/constant_constraint_value.h"
#include "tests/testing/counting_env.h"

namespace smarl::algos {
namespace {

torch::Tensor t64(std::vector<double> values, std::vector<int64_t> shape) {
  return torch::tensor(values, torch::kFloat64).reshape(shape);
}

// 1 env, 2 steps, 2 agents, 2 costs. The penalty sums max(h, 0) over agents and components:
//   t0: h = [[0.5, -0.7], [0.25, -1.0]] -> 0.75; t1: h = [[-0.5, -0.5], [-0.6, 1.0]] -> 1.0.
TEST(Informarl, PenaltyAddsWeightedSumOfPositiveCosts) {
  const auto rewards = t64({-0.1, -0.2}, {1, 2});
  const auto costs = t64({0.5, -0.7, 0.25, -1.0, -0.5, -0.5, -0.6, 1.0}, {1, 2, 2, 2});
  const auto off = penalized_stage_cost(rewards, costs, 0.0);
  EXPECT_NEAR(off[0][0].item<double>(), 0.1, 1e-12);
  EXPECT_NEAR(off[0][1].item<double>(), 0.2, 1e-12);
  const auto on = penalized_stage_cost(rewards, costs, 2.0);
  EXPECT_NEAR(on[0][0].item<double>(), 0.1 + 2.0 * 0.75, 1e-12);
  EXPECT_NEAR(on[0][1].item<double>(), 0.2 + 2.0 * 1.0, 1e-12);
}

TEST(Informarl, LambdaReturnMatchesTheDecOcpGaeStageCostPart) {
  torch::manual_seed(3);
  const auto stage = torch::rand({3, 5}, torch::kFloat64);
  const auto vl = torch::rand({3, 6}, torch::kFloat64);
  const GaeConfig gae{0.9, 0.8};
  const auto ql = compute_lambda_return(stage, vl, gae);
  // T = 1 by hand: Ql = l + γ·Vl(T).
  const auto one = compute_lambda_return(t64({0.3}, {1, 1}), t64({0.0, 2.0}, {1, 2}), gae);
  EXPECT_NEAR(one[0][0].item<double>(), 0.3 + 0.9 * 2.0, 1e-12);
  // Two steps: Ql(0) = l0 + γ[(1−λ)Vl(1) + λ(l1 + γVl(2))].
  const auto two = compute_lambda_return(t64({0.3, 0.5}, {1, 2}), t64({0.0, 1.0, 2.0}, {1, 3}), gae);
  EXPECT_NEAR(two[0][0].item<double>(), 0.3 + 0.9 * (0.2 * 1.0 + 0.8 * (0.5 + 0.9 * 2.0)), 1e-12);
  const auto full = compute_dec_ocp_gae(torch::zeros({3, 5, 1, 1}, torch::kFloat64), stage,
                                        torch::zeros({3, 6, 1, 1}, torch::kFloat64), vl, gae);
  EXPECT_TRUE(torch::allclose(ql, full.ql, 0, 1e-12));
}

// λ = [[1, 3], [0, 2]]; Â_h(t=0) = [[0.4, -0.2], [1.0, 0.5]], Â_l(0) = 0.6:
//   agent 0: −0.6 − (1·0.4 + 3·(−0.2))/2 = −0.6 + 0.1 = −0.5; agent 1: −0.6 − (0 + 1.0)/2 = −1.1.
// InforMARL's update (the Penalty baseline) through the production path, with V_l ≡ c (its value
// network's output layer: the last two parameters): Vl's targets are the λ-returns of the penalised
// stage cost l_t = −r_t + β·Σ_i max(h_t(i), 0), Q(T−1) = l_{T−1} + γc and
// Q(t) = l_t + γ((1−λ)c + λQ(t+1)), computed here from the rollout; the logged Vl loss is
// ½·mean (c − Q)² and the logged target range is Q's. β = 0 gives other targets: the check tells.
TEST(Informarl, UpdateFitsVlToTheLambdaReturnsOfThePenalisedStageCost) {
  const double c = 0.25, beta = 0.5;
  testing::CountingEnv env(2, 2, 8);
  InformarlConfig config;
  config.common.batch_size = 16;  // one minibatch
  config.common.epoch_ppo = 1;
  config.common.use_rnn = false;
  config.cost_weight = beta;
  Informarl algo(config, AlgoContext{env.spec(), 10, 4, torch::kCPU, 2});
  testing::set_constraint_value_to(algo, c, 1);  // Vl's out layer
  const Rollout rollout = algo.collect(env, {1, 2});  // x_0 = 0.1, 1.1 and 0.2, 1.2: h of both signs
  const auto rewards = rollout.rewards.to(torch::kFloat64);             // [T,B]
  const auto positive = torch::relu(rollout.costs.to(torch::kFloat64)).sum({2, 3});  // [T,B]
  ASSERT_GT(positive.sum().item<double>(), 0.1);
  const double gamma = config.common.gamma, lambda = config.common.gae_lambda;
  auto targets = [&](double weight) {
    const auto stage = -rewards + weight * positive;
    auto q = torch::empty_like(stage);
    for (int64_t b = 0; b < 2; ++b) {
      double next = stage[7][b].item<double>() + gamma * c;
      q[7][b] = next;
      for (int64_t t = 6; t >= 0; --t) {
        next = stage[t][b].item<double>() + gamma * ((1 - lambda) * c + lambda * next);
        q[t][b] = next;
      }
    }
    return q;
  };
  const auto q = targets(beta);
  const auto row = algo.update(rollout, 0, env);
  EXPECT_NEAR(row.get("Vl/loss"), 0.5 * (c - q).pow(2).mean().item<double>(), 1e-5);
  EXPECT_NEAR(row.get("Vl/max_target"), q.max().item<double>(), 1e-5);
  EXPECT_NEAR(row.get("Vl/min_target"), q.min().item<double>(), 1e-5);
  EXPECT_GT((targets(0.0) - q).abs().max().item<double>(), 0.1);
}

TEST(InformarlLagr, AdvantageSubtractsMeanOfWeightedConstraintAdvantages) {
  const auto a_l = t64({0.6}, {1, 1});
  const auto a_h = t64({0.4, -0.2, 1.0, 0.5}, {1, 1, 2, 2});
  const auto lambda = t64({1, 3, 0, 2}, {2, 2});
  const auto a = lagrangian_advantage(a_l, a_h, lambda);
  ASSERT_EQ(a.sizes(), torch::IntArrayRef({1, 1, 2}));
  EXPECT_NEAR(a[0][0][0].item<double>(), -0.5, 1e-12);
  EXPECT_NEAR(a[0][0][1].item<double>(), -1.1, 1e-12);
}

// 1 env, 2 steps, 1 agent, 1 cost, γ = 0.9, lr = 0.5, λ = 0.2:
//   mean_t((1−γ)V_h + ratio·Â_h) = ((0.1·1 + 2·0.3) + (0.1·3 + 0.5·(−1))) / 2 = (0.7 − 0.2)/2 = 0.25
//   λ' = 0.2 + 0.5·0.25 = 0.325. With λ = 0 and a negative ascent the projection keeps λ at 0.
TEST(InformarlLagr, MultiplierStepIsProjectedGradientAscent) {
  const auto vh = t64({1, 3}, {1, 2, 1, 1});
  const auto ratio = t64({2, 0.5}, {1, 2, 1});
  const auto a_h = t64({0.3, -1}, {1, 2, 1, 1});
  const auto ascent = lagrange_ascent(vh, ratio, a_h, 0.9);
  EXPECT_NEAR(ascent[0][0].item<double>(), 0.25, 1e-12);
  const auto up = lagrange_multiplier_step(t64({0.2}, {1, 1}), ascent, 0.5);
  EXPECT_NEAR(up[0][0].item<double>(), 0.325, 1e-12);
  const auto down = lagrange_multiplier_step(t64({0.0}, {1, 1}), -ascent, 0.5);
  EXPECT_EQ(down[0][0].item<double>(), 0.0);  // 0 + 0.5·(−0.25) projected to 0
  const auto small = lagrange_multiplier_step(t64({0.2}, {1, 1}), -ascent, 0.5);
  EXPECT_NEAR(small[0][0].item<double>(), 0.075, 1e-12);
}

// The multiplier step through InformarlLagr::update: with Vh's output layer set to the constant c
// (weights 0, bias c) and lr_actor 0 (so the ratio is 1), the per-(env, agent, component)
// normalised Â_h averages to 0 over time, and one minibatch step (2 envs × 8 steps, one epoch)
// moves every λ by lr_lagr·(1 − γ)·c: 0.5 + 2·(1 − 0.99)·3 = 0.56; with c = −30 the step
// 0.5 − 0.6 is projected to 0.
TEST(InformarlLagr, UpdateMovesTheMultipliersByTheAscentOfItsConstraintValue) {
  for (const double c : {3.0, -30.0}) {
    testing::CountingEnv env(2, 2, 8);
    InformarlLagrConfig config;
    config.common.batch_size = 16;
    config.common.epoch_ppo = 1;
    config.common.use_rnn = false;
    config.common.lr_actor = 0.0;
    config.lagr_init = 0.5;
    config.lr_lagr = 2.0;
    InformarlLagr algo(config, AlgoContext{env.spec(), 10, 4, torch::kCPU, 2});
    testing::set_constraint_value_to(algo, c, env.spec().num_costs);
    algo.update(algo.collect(env, {1, 2}), 0, env);
    const double want = std::max(0.0, 0.5 + 2.0 * (1.0 - config.common.gamma) * c);
    ASSERT_EQ(algo.multipliers().sizes(), torch::IntArrayRef({2, env.spec().num_costs}));
    EXPECT_TRUE(torch::allclose(algo.multipliers(), torch::full_like(algo.multipliers(), want), 0, 1e-5))
        << "c = " << c << ": " << algo.multipliers() << " want " << want;
  }
}

// Two agents, two components; threshold 0.1. Agent 0's estimate [0.05, 0.3] exceeds it at c = 1,
// agent 1's [0.1, 0.02] does not (0.1 is not > 0.1): agent 0 takes the constraint step −Â_h(·,0,1),
// agent 1 the task step −Â_l.
TEST(Crpo, SwitchesPerAgentOnBothSidesOfTheThreshold) {
  const auto a_l = t64({0.7, -0.3}, {1, 2});
  const auto a_h = t64({0.1, 0.9, 0.2, 0.4,  //
                        -0.5, -0.8, 0.6, 0.1},
                       {1, 2, 2, 2});
  const auto estimate = t64({0.05, 0.3, 0.1, 0.02}, {2, 2});
  const auto out = crpo_advantage(a_l, a_h, estimate, 0.1);
  EXPECT_TRUE(out.violated[0].item<bool>());
  EXPECT_FALSE(out.violated[1].item<bool>());
  EXPECT_EQ(out.component[0].item<int64_t>(), 1);
  EXPECT_NEAR(out.advantage[0][0][0].item<double>(), -0.9, 1e-12);
  EXPECT_NEAR(out.advantage[0][1][0].item<double>(), 0.8, 1e-12);
  EXPECT_NEAR(out.advantage[0][0][1].item<double>(), -0.7, 1e-12);
  EXPECT_NEAR(out.advantage[0][1][1].item<double>(), 0.3, 1e-12);
  // Lowering the threshold below 0.1 flips agent 1 to its component 0.
  const auto low = crpo_advantage(a_l, a_h, estimate, 0.09);
  EXPECT_TRUE(low.violated[1].item<bool>());
  EXPECT_NEAR(low.advantage[0][0][1].item<double>(), -0.2, 1e-12);
  EXPECT_NEAR(low.advantage[0][1][1].item<double>(), -0.6, 1e-12);
}

// CRPO's constraint estimate J and its branch through Crpo::update. With V_h ≡ c and λ = 1, the
// dec-OCP target at t = 0 is the full-length backup (spec/algos.md §3.1), computed here from the
// rollout's costs alone: G(T) = c, G(t) = max(h⁺_t, (1−γ)·h⁺_t + γ·G(t+1)) (one component), and
// J(i) = mean over envs of G(0). The threshold (cost_limit + tolerance) is put between the two
// agents' J, so exactly one agent takes the constraint step: violated_frac 0.5.
TEST(Crpo, UpdateEstimatesTheConstraintFromTheFirstStepsTargetAndSwitchesPerAgent) {
  testing::CountingEnv env(2, 2, 8);
  CrpoConfig config;
  config.common.batch_size = 16;
  config.common.epoch_ppo = 1;
  config.common.use_rnn = false;
  config.common.gae_lambda = 1.0;
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  const double c = 0.25, gamma = config.common.gamma;
  Crpo collector(config, context);
  const Rollout rollout = collector.collect(env, {1, 2});
  // J(i): the mean over the 2 envs of G(0) on the positive costs.
  const auto first = testing::full_length_backups(torch::relu(rollout.costs), c, gamma)[0].mean(0);
  const std::vector<double> J = {first[0].item<double>(), first[1].item<double>()};
  ASSERT_GT(std::abs(J[0] - J[1]), 1e-3) << "the agents' estimates must differ for the branch test";
  config.cost_tolerance = 0.0;
  config.cost_limit = (J[0] + J[1]) / 2;
  Crpo algo(config, context);
  testing::set_constraint_value_to(algo, c, 1);
  const auto row = algo.update(rollout, 0, env);
  EXPECT_NEAR(row.get("crpo/constraint_max"), std::max(J[0], J[1]), 1e-5);
  EXPECT_EQ(row.get("crpo/violated_frac"), 0.5);
  // Above both estimates no agent is violated; below both, both are.
  for (const auto& [limit, frac] : {std::pair{std::max(J[0], J[1]) + 0.01, 0.0},
                                    std::pair{std::min(J[0], J[1]) - 0.01, 1.0}}) {
    config.cost_limit = limit;
    Crpo other(config, context);
    testing::set_constraint_value_to(other, c, 1);
    EXPECT_EQ(other.update(rollout, 0, env).get("crpo/violated_frac"), frac) << "limit " << limit;
  }
}

// The recipe's lr_schedule reaches every optimiser, the constraint value's included: "linear"
// scales each configured rate by 1 − k/K at iteration k of K = 10 (so 0.6 at k = 4 and 0.1 at the
// last, k = 9, and beyond it); "constant" leaves them.
TEST(Crpo, LinearLearningRateScheduleScalesEveryOptimiser) {
  testing::CountingEnv env(2, 2, 8);
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  CrpoConfig config;
  config.common.batch_size = 16;
  config.common.use_rnn = false;
  config.common.lr_actor = 3e-4;
  config.common.lr_Vl = 1e-3;
  config.lr_Vh = 2e-3;
  Crpo constant(config, context);
  constant.begin_iteration(4);
  EXPECT_EQ(constant.learning_rates(), (std::vector<double>{3e-4, 1e-3, 2e-3}));
  config.common.lr_schedule = "linear";
  Crpo linear(config, context);
  for (const auto& [k, scale] :
       std::vector<std::pair<int64_t, double>>{{0, 1.0}, {4, 0.6}, {9, 0.1}, {12, 0.1}}) {
    linear.begin_iteration(k);
    const auto rates = linear.learning_rates();
    ASSERT_EQ(rates.size(), 3u);
    EXPECT_NEAR(rates[0], 3e-4 * scale, 1e-15) << k;
    EXPECT_NEAR(rates[1], 1e-3 * scale, 1e-15) << k;
    EXPECT_NEAR(rates[2], 2e-3 * scale, 1e-15) << k;
  }
  // The scaled rate is the one the update steps with (logged as policy/lr).
  linear.begin_iteration(4);
  const auto row = linear.update(linear.collect(env, {1, 2}), 4, env);
  EXPECT_NEAR(row.get("policy/lr"), 3e-4 * 0.6, 1e-15);
}

// HCBF-CRPO's barrier is h(x_0..x_T): the stored costs with the final state's cost appended.
TEST(Hcbfcrpo, BarrierIsTheHandCraftedCostWithTheFinalState) {
  Rollout r;
  r.steps = 2;
  r.num_envs = 1;
  r.costs = t64({-0.6, 0.7, -0.5, -0.9}, {2, 1, 1, 2});  // [T,B,N,H]
  r.final_costs = t64({0.55, -1.0}, {1, 1, 2});          // [B,N,H]
  const auto h = hand_crafted_barrier(r);
  ASSERT_EQ(h.sizes(), torch::IntArrayRef({1, 3, 1, 2}));
  EXPECT_EQ(h[0][0][0][1].item<double>(), 0.7);
  EXPECT_EQ(h[0][1][0][0].item<double>(), -0.5);
  EXPECT_EQ(h[0][2][0][0].item<double>(), 0.55);
  EXPECT_EQ(h[0][2][0][1].item<double>(), -1.0);
}

// HCBF-CRPO's update wiring: its CBF term is the hand-crafted h of the rollout (its costs and the
// final state's) in DGPPO's advantage. CountingEnv episodes started at x ≥ 10 keep h = x − 0.5 ≥ 1.5
// for all 8 steps (|a| ≤ 1), so ḣ = (h_{t+1} − h_t)/dt + α·h_t ≥ −1/0.1 + 10·1.5 = 5 > 0 everywhere:
// no step is safe (safe_data 0), the cost advantage is masked away and at ratio 1 PPO's surrogate is
// w·mean over (t, b, i) of (ḣ + eps), computed here from the rollout's h alone.
TEST(Hcbfcrpo, UpdateFeedsPpoTheCbfTermOfTheHandCraftedBarrier) {
  testing::CountingEnv env(2, 2, 8);
  DgppoConfig config;
  config.common.batch_size = 16;  // 2 envs x T 8: one minibatch
  config.common.rnn_step = 4;
  config.common.use_rnn = false;
  config.common.epoch_ppo = 1;
  config.cbf_weight = 2.0;
  Hcbfcrpo algo(config, AlgoContext{env.spec(), 10, 4, torch::kCPU, 2});
  const Rollout rollout = algo.collect(env, {100, 120});  // x_0 = 10, 11 and 12, 13
  const auto h = torch::cat({rollout.costs, rollout.final_costs.unsqueeze(0)}).to(torch::kFloat64);  // [T+1,B,N,1]
  const double dt = env.spec().dt;
  const auto h_dot = (h.narrow(0, 1, 8) - h.narrow(0, 0, 8)) / dt + config.alpha * h.narrow(0, 0, 8);
  ASSERT_GT(h_dot.min().item<double>(), 0.0);
  const double expected = config.cbf_weight * (h_dot + config.cbf_eps).mean().item<double>();
  const auto row = algo.update(rollout, 0, env);
  EXPECT_EQ(row.get("eval/safe_data"), 0.0);
  const double surrogate = row.get("policy/loss") + config.common.coef_ent * row.get("policy/entropy");
  EXPECT_NEAR(surrogate, expected, 1e-4 * expected);
  // Without the final state (h_T = h_{T-1}) the last step's term would differ: the check tells.
  auto h_no_final = h.clone();
  h_no_final[8].copy_(h[7]);
  const auto stale = (h_no_final.narrow(0, 1, 8) - h_no_final.narrow(0, 0, 8)) / dt + config.alpha * h_no_final.narrow(0, 0, 8);
  EXPECT_GT(std::abs(config.cbf_weight * (stale + config.cbf_eps).mean().item<double>() - expected), 1e-2);
}

}  // namespace
}  // namespace smarl::algos
