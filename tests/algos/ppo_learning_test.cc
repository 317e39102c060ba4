// The PPO machinery measurably learns on a toy env: in CountingEnv the reward is −Σ_i x_i and
// x_{t+1} = x_t + a_t, so the best policy pushes every action to −1.
#include <gtest/gtest.h>

#include "algos/advantage.h"
#include "algos/dec_ocp_gae.h"
#include "algos/on_policy_core.h"
#include "tests/testing/counting_env.h"

namespace smarl::algos {
namespace {

TEST(PpoLearning, ActionsMoveTowardTheRewardOnAToyEnv) {
  torch::set_num_threads(1);
  testing::CountingEnv env(16, 2, 16);
  OnPolicyConfig config;
  config.batch_size = 16 * 16;
  config.lr_actor = 3e-3;
  config.coef_ent = 0.0;
  config.use_rnn = false;
  AlgoContext context{env.spec(), 40, 7, torch::kCPU};
  OnPolicyCore core(config, context);
  auto mean_action = [&](int64_t iteration) {
    std::vector<uint64_t> seeds(16);
    for (int b = 0; b < 16; ++b) seeds[b] = b % 5;
    return core.collect(env, seeds).actions.mean().item<double>();
  };
  const double before = mean_action(0);
  for (int64_t it = 0; it < 40; ++it) {
    std::vector<uint64_t> seeds(16);
    for (int b = 0; b < 16; ++b) seeds[b] = (it * 16 + b) % 5;
    const Rollout rollout = core.collect(env, seeds);
    const auto vl = core.scan_vl(rollout);
    const auto h = rollout.costs.transpose(0, 1);
    const auto vh = torch::zeros({16, 17, 2, 1});
    const auto ql = compute_dec_ocp_gae(h, -rollout.rewards.transpose(0, 1), vh, vl,
                                        GaeConfig{config.gamma, config.gae_lambda})
                        .ql;
    const auto a_l = normalize_over_time(ql - vl.narrow(1, 0, 16));
    const auto advantage = (-a_l).unsqueeze(-1).expand({16, 16, 2}).contiguous();
    core::MetricsRow row;
    for (const auto& index : core.minibatches(16, 16)) {
      const Rollout mb = rollout.select_envs(index);
      core.update_vl(mb, ql.index_select(0, index), row);
      core.update_policy(mb, advantage.index_select(0, index), row);
    }
  }
  const double after = mean_action(40);
  EXPECT_NEAR(before, 0.0, 0.2);
  EXPECT_LT(after, before - 0.3) << "mean action " << before << " -> " << after;
}

}  // namespace
}  // namespace smarl::algos
