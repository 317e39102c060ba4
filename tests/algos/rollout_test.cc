#include "algos/rollout.h"

#include <gtest/gtest.h>

#include "tests/testing/counting_env.h"

namespace smarl::algos {
namespace {

// The policy's "state" counts steps: s_t = t (a [B,N,1] tensor), a_t = 0.1, log π = −s_t.
PolicyStep counting_policy(const core::GraphBatch& graph, const torch::Tensor& state) {
  return PolicyStep{torch::full({graph.num_envs(), graph.num_agents(), 1}, 0.1), -state.squeeze(-1),
                    state + 1};
}

TEST(Rollout, StoresPreStepRewardsCostsGraphsAndStates) {
  testing::CountingEnv env(3, 2, 4);
  CollectOptions options;
  options.stored_state = StoredState::kPreStep;
  const auto rollout =
      collect_rollout(env, {0, 10, 20}, torch::zeros({3, 2, 1}), counting_policy, options);
  ASSERT_EQ(rollout.steps, 4);
  ASSERT_EQ(rollout.num_envs, 3);
  EXPECT_EQ(rollout.graphs.num_envs(), 12);
  for (int t = 0; t < 4; ++t) {
    for (int b = 0; b < 3; ++b) {
      // x_t(i) = b + i + 0.1 t; reward of the pre-step state −Σ_i x_t(i) = −(2b + 1 + 0.2 t).
      EXPECT_NEAR(rollout.rewards[t][b].item<float>(), -(2 * b + 1 + 0.2 * t), 1e-5);
      EXPECT_NEAR(rollout.costs[t][b][1][0].item<float>(), b + 1 + 0.1 * t - 0.5, 1e-5);
      EXPECT_NEAR(rollout.graphs.nodes[t * 3 + b][0][0].item<float>(), b + 0.1 * t, 1e-5);
      EXPECT_EQ(rollout.rnn_states[t][b][0][0].item<float>(), t);  // the state fed at step t
      EXPECT_EQ(rollout.log_probs[t][b][1].item<float>(), -t);
      EXPECT_NEAR(rollout.actions[t][b][0][0].item<float>(), 0.1, 1e-7);
    }
  }
  EXPECT_NEAR(rollout.final_graph.nodes[2][1][0].item<float>(), 2 + 1 + 0.4, 1e-5);
  EXPECT_NEAR(rollout.graph_at(2).nodes[1][0][0].item<float>(), 1.2, 1e-5);
  EXPECT_NEAR(rollout.graphs_with_final().nodes[4 * 3 + 1][0][0].item<float>(), 1.4, 1e-5);
}

TEST(Rollout, PostStepStatesAndEnvSelection) {
  testing::CountingEnv env(3, 2, 4);
  CollectOptions options;
  options.steps = 3;
  options.stored_state = StoredState::kPostStep;
  const auto rollout =
      collect_rollout(env, {0, 10, 20}, torch::zeros({3, 2, 1}), counting_policy, options);
  EXPECT_EQ(rollout.steps, 3);
  EXPECT_EQ(rollout.rnn_states[0][0][0][0].item<float>(), 1);  // state after consuming x_0
  const auto mb = rollout.select_envs(torch::tensor({2, 0}));
  EXPECT_EQ(mb.num_envs, 2);
  EXPECT_EQ(mb.graphs.num_envs(), 6);
  EXPECT_NEAR(mb.rewards[1][0].item<float>(), rollout.rewards[1][2].item<float>(), 0);
  EXPECT_NEAR(mb.graphs.nodes[1 * 2 + 0][0][0].item<float>(), 2.1, 1e-5);  // env 2 at t = 1
  EXPECT_NEAR(mb.final_graph.nodes[1][0][0].item<float>(), 0.3, 1e-5);     // env 0 at t = 3
}

}  // namespace
}  // namespace smarl::algos
