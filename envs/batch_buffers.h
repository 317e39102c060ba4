// The plumbing every batched env shares: the output buffers it fills row by row on its thread pool
// (uninitialised graph and step tensors shaped by the env's spec, one env's rows of them), the
// action and index checks, and the reset / step / cost loops over the envs. Env b only ever writes
// row b, so results are bitwise the same for every thread count.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/errors.h"
#include "core/graph.h"
#include "core/rng.h"
#include "core/thread_pool.h"
#include "envs/graph_rows.h"
#include "envs/vec_env.h"

namespace smarl::envs {

// Uninitialised graph tensors for B envs of `spec`: nodes [B,V,F], node_type [B,V],
// senders [B,N,K], edges [B,N,K,E], mask [B,N,K]; every row must be written by the env.
core::GraphBatch empty_graph_batch(const EnvSpec& spec, int64_t num_envs);

// A step's results for B envs, uninitialised: that graph, reward [B], cost [B,N,H], done [B].
StepResult empty_step_result(const EnvSpec& spec, int64_t num_envs);

// actions [B,N,A] (any device or dtype) checked against the spec, as contiguous CPU float32.
torch::Tensor cpu_actions(const torch::Tensor& actions, const EnvSpec& spec, int64_t num_envs);

// Env b's rows of `graph` (shaped by `spec`), after copying `node_types` [V] into its node_type
// row: the node types are fixed per env, so every writer starts from the same row.
GraphRows env_rows(core::GraphBatch& graph, const EnvSpec& spec, int64_t b,
                   const std::vector<int64_t>& node_types);

// A new graph batch of `num_envs` envs, written on `pool`: write_rows(b, rows) fills env b's
// GraphRows (its node_type row is already `node_types`).
template <class WriteRows>
core::GraphBatch fill_graph_batch(core::ThreadPool& pool, const EnvSpec& spec, int64_t num_envs,
                                  const std::vector<int64_t>& node_types,
                                  const WriteRows& write_rows) {
  core::GraphBatch graph = empty_graph_batch(spec, num_envs);
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) write_rows(b, env_rows(graph, spec, b, node_types));
  });
  return graph;
}

// Throws unless 0 <= env_index < num_envs ("env index 7").
void check_env_index(int64_t env_index, int64_t num_envs);

// Copies a policy's actions [count] into `out`, each clipped to [-1, 1] (every env's input limit).
void clip_actions(const float* actions, int64_t count, float* out);

// reset(seeds) of a batched env: one seed per env is checked, then reset_env(b, rng) runs for
// every env on `pool` with rng seeded by seeds[b].
template <class ResetEnv>
void reset_envs(core::ThreadPool& pool, const std::vector<uint64_t>& seeds, int64_t num_envs,
                const ResetEnv& reset_env) {
  SMARL_CHECK(static_cast<int64_t>(seeds.size()) == num_envs,
              "reset needs " << num_envs << " seeds, got " << seeds.size());
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) {
      core::Rng rng(seeds[b]);
      reset_env(b, rng);
    }
  });
}

// cost() of a batched env: [B,N,H] float32, env b's [N,H] rows written by write_cost(b, rows).
template <class WriteCost>
torch::Tensor batch_costs(core::ThreadPool& pool, const EnvSpec& spec, int64_t num_envs,
                          const WriteCost& write_cost) {
  const int64_t per_env = static_cast<int64_t>(spec.num_agents) * spec.num_costs;
  torch::Tensor out = torch::empty({num_envs, spec.num_agents, spec.num_costs}, torch::kFloat32);
  float* ptr = out.data_ptr<float>();
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) write_cost(b, ptr + b * per_env);
  });
  return out;
}

// goal_rate() of a batched env: [B] float64, env b's share given by goal_share(b).
template <class GoalShare>
torch::Tensor batch_goal_rates(core::ThreadPool& pool, int64_t num_envs,
                               const GoalShare& goal_share) {
  torch::Tensor out = torch::empty({num_envs}, torch::kFloat64);
  double* rate = out.data_ptr<double>();
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) rate[b] = goal_share(b);
  });
  return out;
}

// agent_goal_distance() of a batched env with assigned goals: [B,N] float32, row b the distances
// |targets_of(b)[i] - positions_of(b)[i]| (both [N] per env).
template <class Targets, class Positions>
torch::Tensor batch_goal_distances(core::ThreadPool& pool, int64_t num_envs, int64_t num_agents,
                                   const Targets& targets_of, const Positions& positions_of) {
  torch::Tensor out = torch::empty({num_envs, num_agents}, torch::kFloat32);
  float* distance = out.data_ptr<float>();
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) {
      const auto& targets = targets_of(b);
      const auto& positions = positions_of(b);
      SMARL_CHECK(static_cast<int64_t>(targets.size()) == num_agents &&
                      static_cast<int64_t>(positions.size()) == num_agents,
                  "assigned goals need one target per agent: " << targets.size() << " targets, "
                                                               << positions.size() << " agents");
      for (int64_t i = 0; i < num_agents; ++i) {
        distance[b * num_agents + i] = (targets[i] - positions[i]).norm();
      }
    }
  });
  return out;
}

// agent_speed() of a batched env: [B,N] float32, entry (b, i) = speed_of(b, i).
template <class SpeedOf>
torch::Tensor batch_agent_speeds(core::ThreadPool& pool, int64_t num_envs, int64_t num_agents,
                                 const SpeedOf& speed_of) {
  torch::Tensor out = torch::empty({num_envs, num_agents}, torch::kFloat32);
  float* speed = out.data_ptr<float>();
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) {
      for (int64_t i = 0; i < num_agents; ++i) speed[b * num_agents + i] = speed_of(b, i);
    }
  });
  return out;
}

// One env's part of a step: its actions as the policy gave them, and where its results go.
struct EnvStepRows {
  const float* action;  // [N,A], not yet clipped
  float* reward;        // the env's reward of the pre-step state
  float* cost;          // [N,H] its cost of the pre-step state
  bool* done;           // whether this step completes max_steps steps since reset
  GraphRows graph;      // its rows of the post-step graph (node_type row already written)
  // The env this thread steps after this one (-1: none), e.g. to prefetch its state: another
  // thread's envs may be stepping (and allocating) at the same time.
  int64_t next_env = -1;
};

// step(actions) of a batched env: actions [B,N,A] checked, then step_env(b, rows) for every env
// on `pool`, each filling its rows of the StepResult.
template <class StepEnv>
StepResult step_envs(core::ThreadPool& pool, const EnvSpec& spec, int64_t num_envs,
                     const torch::Tensor& actions, const std::vector<int64_t>& node_types,
                     const StepEnv& step_env) {
  const torch::Tensor a = cpu_actions(actions, spec, num_envs);
  const float* action = a.data_ptr<float>();
  StepResult result = empty_step_result(spec, num_envs);
  float* reward = result.reward.data_ptr<float>();
  float* cost = result.cost.data_ptr<float>();
  bool* done = result.done.data_ptr<bool>();
  const int64_t actions_per_env = static_cast<int64_t>(spec.num_agents) * spec.action_dim;
  const int64_t costs_per_env = static_cast<int64_t>(spec.num_agents) * spec.num_costs;
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) {
      step_env(b, EnvStepRows{action + b * actions_per_env, reward + b, cost + b * costs_per_env,
                              done + b, env_rows(result.graph, spec, b, node_types),
                              b + 1 < end ? b + 1 : -1});
    }
  });
  return result;
}

}  // namespace smarl::envs
