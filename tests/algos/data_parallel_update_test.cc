// Data-parallel equivalence (DESIGN §9): for one fixed rollout, two ranks that each update on half
// of its envs compute the same averaged gradient and take the same Adam step as one process that
// updates on all of them. Every mean in the losses is over equal halves (advantages are
// normalised per env over time, targets are per env), so the mean of the two ranks' gradients is
// the whole batch's gradient; only the order of float sums differs.
#include <type_traits>

#include <gtest/gtest.h>

#include "algos/informarl/informarl.h"
#include "algos/informarl_lagr/informarl_lagr.h"
#include "tests/testing/counting_env.h"
#include "tests/testing/local_ranks.h"

namespace smarl::algos {
namespace {

std::vector<torch::Tensor> clones(const std::vector<torch::Tensor>& tensors) {
  std::vector<torch::Tensor> out;
  for (const auto& t : tensors) out.push_back(t.defined() ? t.detach().clone() : torch::Tensor());
  return out;
}

std::vector<torch::Tensor> grads_of(const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> out;
  for (const auto& p : params) out.push_back(p.grad());
  return clones(out);
}

// The gradients agree to 1e-5 of the largest entry. Adam's first step moves each parameter by
// lr·g/(|g| + eps) ≈ ±lr, so it is compared where |g| is above 1e-3 of the largest entry (below,
// float noise may flip the sign of a near-zero gradient and the step with it).
void expect_same_step(const std::vector<torch::Tensor>& grads_one, const std::vector<torch::Tensor>& grads_ranks,
                      const std::vector<torch::Tensor>& before, const std::vector<torch::Tensor>& after_one,
                      const std::vector<torch::Tensor>& after_ranks, double lr) {
  ASSERT_EQ(grads_one.size(), grads_ranks.size());
  double largest = 0;
  for (const auto& g : grads_one) {
    if (g.defined()) largest = std::max(largest, g.abs().max().item<double>());
  }
  ASSERT_GT(largest, 0.0);
  int64_t compared_steps = 0;
  for (size_t i = 0; i < grads_one.size(); ++i) {
    ASSERT_EQ(grads_one[i].defined(), grads_ranks[i].defined()) << "parameter " << i;
    if (!grads_one[i].defined()) continue;
    EXPECT_LE((grads_one[i] - grads_ranks[i]).abs().max().item<double>(), 1e-5 * largest) << "gradient " << i;
    const auto clear = grads_one[i].abs() > 1e-3 * largest;
    const auto step_one = (after_one[i] - before[i]).masked_select(clear);
    const auto step_ranks = (after_ranks[i] - before[i]).masked_select(clear);
    compared_steps += step_one.numel();
    if (step_one.numel() > 0) {
      EXPECT_LE((step_one - step_ranks).abs().max().item<double>(), 1e-3 * lr) << "step " << i;
      EXPECT_GT(step_one.abs().max().item<double>(), 0.5 * lr) << "parameter " << i << " did not move";
    }
  }
  EXPECT_GT(compared_steps, 100);
}

template <class Algo, class Config>
void check_two_ranks_step_like_one_process(Config config) {
  constexpr int64_t kEnvs = 4, kAgents = 2, kSteps = 8;
  config.common.epoch_ppo = 1;
  config.common.use_rnn = false;
  config.common.batch_size = kEnvs * kSteps;  // one minibatch: every env
  testing::CountingEnv env(kEnvs, kAgents, kSteps);
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, kEnvs};
  Algo one(config, context);
  const Rollout rollout = one.collect(env, {1, 2, 3, 4});
  const auto before = clones(one.parameters());
  const auto row_one = one.update(rollout, 0, env);
  const auto grads_one = grads_of(one.parameters());
  const auto after_one = clones(one.parameters());

  std::vector<std::vector<torch::Tensor>> grads(2), after(2);
  std::vector<torch::Tensor> multipliers(2);
  std::vector<core::MetricsRow> rows(2);
  testing::run_local_ranks("update_equivalence", 2, [&](std::shared_ptr<core::Communicator> ranks) {
    const int r = ranks->rank();
    Config half = config;
    half.common.batch_size = kEnvs / 2 * kSteps;  // one minibatch: the rank's envs
    AlgoContext rank_context = context;
    rank_context.num_envs = kEnvs / 2;
    rank_context.communicator = ranks;
    Algo algo(half, rank_context);
    {
      // The two ranks are built concurrently from LibTorch's one default generator: start them
      // from the one process's initial networks.
      torch::NoGradGuard no_grad;
      auto params = algo.parameters();
      for (size_t i = 0; i < params.size(); ++i) params[i].copy_(before[i]);
    }
    ranks->barrier();
    testing::CountingEnv own(kEnvs / 2, kAgents, kSteps);
    const auto mine = rollout.select_envs(torch::arange(r * kEnvs / 2, (r + 1) * kEnvs / 2, torch::kLong));
    rows[r] = algo.update(mine, 0, own);
    grads[r] = grads_of(algo.parameters());
    after[r] = clones(algo.parameters());
    if constexpr (std::is_same_v<Algo, InformarlLagr>) multipliers[r] = algo.multipliers().clone();
  });
  for (int r = 0; r < 2; ++r) {
    SCOPED_TRACE("rank " + std::to_string(r));
    expect_same_step(grads_one, grads[r], before, after_one, after[r], config.common.lr_actor);
    // The logged norms are those of the averaged gradient, before clipping.
    for (const char* key : {"Vl/grad_norm", "policy/grad_norm"}) {
      EXPECT_NEAR(rows[r].get(key), row_one.get(key), 1e-5 * row_one.get(key)) << key;
    }
  }
  for (size_t i = 0; i < after[0].size(); ++i) {
    EXPECT_TRUE(torch::equal(after[0][i], after[1][i])) << "the ranks' networks differ at " << i;
  }
  if constexpr (std::is_same_v<Algo, InformarlLagr>) {
    EXPECT_GT((one.multipliers() - config.lagr_init).abs().max().template item<double>(), 1e-4);  // λ moved
    for (int r = 0; r < 2; ++r) {
      EXPECT_TRUE(torch::allclose(multipliers[r], one.multipliers(), 0, 1e-6)) << multipliers[r] << one.multipliers();
    }
  }
}

TEST(DataParallelUpdate, TwoRanksOnHalfTheEnvsStepLikeOneProcessOnAllInformarl) {
  InformarlConfig config;
  config.cost_weight = 0.1;
  check_two_ranks_step_like_one_process<Informarl>(config);
}

// The Lagrangian's Vh network and multipliers too: the multipliers' ascent is averaged over the
// ranks, so λ after the update is the one process's.
TEST(DataParallelUpdate, TwoRanksOnHalfTheEnvsStepLikeOneProcessOnAllInformarlLagr) {
  InformarlLagrConfig config;
  config.lr_lagr = 0.5;
  check_two_ranks_step_like_one_process<InformarlLagr>(config);
}

}  // namespace
}  // namespace smarl::algos
