// Rollout storage and batched collection (spec/algos.md §2, DESIGN §5). Storage is time-major: a
// step's graphs of all B envs are contiguous, and graph t·B + b is env b at step t, matching the
// sequence layout of the models.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"
#include "envs/vec_env.h"

namespace smarl::algos {

struct Rollout {
  int64_t steps = 0;             // T
  int64_t num_envs = 0;          // B
  core::GraphBatch graphs;       // [T·B,...] the graph of x_t, row t·B + b
  core::GraphBatch final_graph;  // [B,...] x_T (the graph after the last step)
  torch::Tensor actions;         // [T,B,N,A] squashed actions
  torch::Tensor rnn_states;      // [T,B,N,L,C,W] the actor's state (see StoredState)
  torch::Tensor rewards;         // [T,B] reward of (x_t, a_t)
  torch::Tensor costs;           // [T,B,N,H] h(x_t)
  torch::Tensor final_costs;     // [B,N,H] h(x_T) (the hand-crafted CBF's bootstrap)
  torch::Tensor log_probs;       // [T,B,N] log π(a_t) at collection (undefined when deterministic)

  // The rows of envs `env_index` ([M] int64), every step: a minibatch of whole episodes.
  Rollout select_envs(const torch::Tensor& env_index) const;
  // Graph of step t for every env: [B,...].
  core::GraphBatch graph_at(int64_t t) const;
  // All graphs x_0..x_T as [(T+1)·B,...] (the final graph appended as step T).
  core::GraphBatch graphs_with_final() const;
};

struct PolicyStep {
  torch::Tensor action;     // [B,N,A]
  torch::Tensor log_prob;   // [B,N] (may be undefined for a deterministic policy)
  torch::Tensor rnn_state;  // the state after consuming the graph
};

// One batched policy call for all B envs: graph [B,...], state before the step.
using PolicyFn = std::function<PolicyStep(const core::GraphBatch& graph, const torch::Tensor& state)>;

// Which actor state the rollout stores at step t: the state fed to the policy with x_t (the
// reference's stochastic collect) or the state after it (its test_rollout / DGPPO det rollout).
enum class StoredState { kPreStep, kPostStep };

struct CollectOptions {
  int64_t steps = 0;                   // T (0: the env's max_steps)
  StoredState stored_state = StoredState::kPreStep;
  // Called with the env in state x_t for t = 0..T (before each step and after the last), e.g. to
  // render frames.
  std::function<void(const envs::VecEnv& env, int64_t t)> observer;
};

// Resets env i from seeds[i], then runs T steps with one policy call per step for all envs.
// `initial_state` [B,...] is the actor state before step 0. The storage lives on the CPU.
Rollout collect_rollout(envs::VecEnv& env, const std::vector<uint64_t>& seeds,
                        const torch::Tensor& initial_state, const PolicyFn& policy,
                        const CollectOptions& options);

// Stacks graphs (all of the same shape [B,...]) into [count·B,...] in order.
core::GraphBatch concat_graphs(const std::vector<core::GraphBatch>& graphs);

}  // namespace smarl::algos
