// Checks an env's declared point reflection (EnvSpec::point_reflection) against the env itself:
// two envs, one holding a scene and one its 180° rotation, stepped side by side with actions a
// and R·a, must report the same rewards and costs, and the rotated env's graphs must equal the
// reflection of the original's on the fixed rows (agents, goals) and slot by slot up to the
// order of the slots. The tests build the rotated scene by hand for each env family.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/graph_reflection.h"
#include "envs/vec_env.h"

namespace smarl::testing {

// Double-integrator agent states [x, y, vx, vy, x, y, ...] (N * 4 floats) rotated by 180° about
// the centre of the square arena [0, area]²: positions p -> (area, area) - p, velocities -v.
inline void rotate_agent_states(std::vector<float>& agents, float area) {
  for (size_t i = 0; i + 3 < agents.size(); i += 4) {
    agents[i] = area - agents[i];
    agents[i + 1] = area - agents[i + 1];
    agents[i + 2] = -agents[i + 2];
    agents[i + 3] = -agents[i + 3];
  }
}

// Every active slot of agent i of env 0 as (edge features, sender features), rounded to 1e-4 so
// that rounding noise sorts alike, and sorted.
inline std::vector<std::vector<float>> active_slots(const core::GraphBatch& g, int64_t i) {
  std::vector<std::vector<float>> slots;
  const auto edges = g.edges[0][i], mask = g.mask[0][i], senders = g.senders[0][i];
  for (int64_t k = 0; k < mask.size(0); ++k) {
    if (!mask[k].item<bool>()) continue;
    const auto e = edges[k].contiguous();
    const auto f = g.nodes[0][senders[k].item<int64_t>()].contiguous();
    std::vector<float> row(e.data_ptr<float>(), e.data_ptr<float>() + e.numel());
    row.insert(row.end(), f.data_ptr<float>(), f.data_ptr<float>() + f.numel());
    for (auto& v : row) v = std::round(v * 1e4f) / 1e4f;
    slots.push_back(row);
  }
  std::sort(slots.begin(), slots.end());
  return slots;
}

// Expects `rotated` to be the reflection of `original` (see the top of this file). Returns the
// number of active slots whose sender has a 1 in node column `counted_column` (e.g. the LiDAR hit
// or obstacle indicator), so that a test can insist that such slots were compared at all.
inline int expect_reflected(const core::GraphBatch& original, const core::GraphBatch& rotated,
                            const core::GraphReflection& reflection, int64_t fixed_rows,
                            int64_t counted_column) {
  const auto mapped = reflection.apply(original);
  EXPECT_LT((mapped.nodes.narrow(1, 0, fixed_rows) - rotated.nodes.narrow(1, 0, fixed_rows))
                .abs()
                .max()
                .item<float>(),
            1e-5f);
  const int64_t edge_dim = original.edges.size(-1);
  int counted = 0;
  for (int64_t i = 0; i < original.num_agents(); ++i) {
    const auto a = active_slots(mapped, i), b = active_slots(rotated, i);
    EXPECT_EQ(a.size(), b.size()) << "agent " << i;
    if (a.size() != b.size()) continue;
    for (size_t k = 0; k < a.size(); ++k) {
      for (size_t c = 0; c < a[k].size(); ++c) {
        EXPECT_NEAR(a[k][c], b[k][c], 2e-4) << "agent " << i << " slot " << k << " column " << c;
      }
      if (a[k][edge_dim + counted_column] == 1.0f) ++counted;
    }
  }
  return counted;
}

// Steps `original` and `turned` (the rotated scene) `steps` times with uniform random actions a
// and R·a, expecting equal rewards and costs and reflected graphs. Returns expect_reflected's
// count summed over the steps, the initial graphs included.
inline int expect_rotation_commutes(envs::VecEnv& original, envs::VecEnv& turned,
                                    const core::GraphBatch& original_graph,
                                    const core::GraphBatch& turned_graph, int64_t fixed_rows,
                                    int64_t counted_column, int steps, uint64_t seed) {
  const auto& reflection = *original.spec().point_reflection;
  int counted =
      expect_reflected(original_graph, turned_graph, reflection, fixed_rows, counted_column);
  torch::manual_seed(seed);
  const int64_t n = original.spec().num_agents, a_dim = original.spec().action_dim;
  for (int t = 0; t < steps; ++t) {
    const auto action = torch::rand({1, n, a_dim}) * 2 - 1;
    const envs::StepResult a = original.step(action);
    const envs::StepResult b = turned.step(reflection.apply_to_action(action));
    EXPECT_NEAR(a.reward.item<float>(), b.reward.item<float>(), 1e-5) << "step " << t;
    EXPECT_LT((a.cost - b.cost).abs().max().item<float>(), 1e-4) << "step " << t;
    if (a.done.item<bool>()) break;
    counted += expect_reflected(a.graph, b.graph, reflection, fixed_rows, counted_column);
  }
  return counted;
}

}  // namespace smarl::testing
