// One instance of a contact env: its Bullet world (planar_world.h), its state, and how it turns
// into reward, cost, graph and picture. The batched engine (contact_vec_env.h) owns B of them and
// the threads; a task never touches threads and writes only the rows it is given.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/rng.h"
#include "envs/contact/planar_world.h"
#include "envs/graph_rows.h"
#include "envs/render.h"

namespace smarl::envs::contact {

inline constexpr int kActionDim = 2;
inline constexpr int kEdgeDim = 4;  // [p_i - p_s, v_i - v_s]

class ContactTask {
 public:
  virtual ~ContactTask() = default;
  // Samples a new episode and restarts the world.
  virtual void reset(core::Rng& rng) = 0;
  // Reward and cost of the current state (the pre-step state when step() reports them).
  virtual float reward() const = 0;
  virtual void write_cost(float* cost) const = 0;  // [N,H]
  // Whether the current state completes the task: the object at its goal within the task's
  // success tolerance (eval/goal_rate is 1 then, else 0).
  virtual bool at_goal() const = 0;
  // Advances one env step under actions [N,2], already clipped to [-1, 1].
  virtual void step(const float* action) = 0;
  virtual void write_graph(const GraphRows& rows) const = 0;
  virtual RenderScene render() const = 0;
  // The task's Bullet world.
  virtual PlanarWorld& world() = 0;
  virtual const PlanarWorld& world() const = 0;
};

// The reference's cost margin and clip (spec §0): safe values in [-1, -0.5], unsafe in [0.5, 1].
inline float cost_margin(float h) {
  return std::clamp(h <= 0.0f ? h - 0.5f : h + 0.5f, -1.0f, 1.0f);
}

// The box tasks' reward (ReverseTransport's, spec/envs.md §9; Transport has the same) at distance d
// of the box centre from its goal: -0.01 d - 0.001 [d > dist2goal].
inline float box_goal_reward(float d, float dist2goal) {
  return -0.01f * d - 0.001f * (d > dist2goal ? 1.0f : 0.0f);
}

// atan2(sin(a - b), cos(a - b)) in [-pi, pi] (spec §10).
inline float angle_diff(float a, float b) { return std::atan2(std::sin(a - b), std::cos(a - b)); }

inline float distance(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  const float dx = a.x() - b.x(), dy = a.y() - b.y();
  return std::sqrt(dx * dx + dy * dy);
}

// Distance from agent i to its nearest other agent (+inf for a single agent). points: [N].
inline float nearest_other(const std::vector<Eigen::Vector2f>& points, int i) {
  float best = INFINITY;
  for (int j = 0; j < static_cast<int>(points.size()); ++j) {
    if (j != i) best = std::min(best, distance(points[i], points[j]));
  }
  return best;
}

// The fully connected agent block of the contact envs (spec §9-10): agent i's first N-1 slots
// hold every other agent in index order, feature [p_i - p_j, v_i - v_j], always active.
// positions, velocities: [N]; num_slots: K of the graph.
inline void write_agent_slots(const std::vector<Eigen::Vector2f>& positions,
                              const std::vector<Eigen::Vector2f>& velocities, int num_slots,
                              const GraphRows& rows) {
  const int n = static_cast<int>(positions.size());
  for (int i = 0; i < n; ++i) {
    int slot = 0;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const size_t at = static_cast<size_t>(i) * num_slots + slot;
      rows.senders[at] = j;
      rows.mask[at] = true;
      float* e = rows.edges + at * kEdgeDim;
      e[0] = positions[i].x() - positions[j].x();
      e[1] = positions[i].y() - positions[j].y();
      e[2] = velocities[i].x() - velocities[j].x();
      e[3] = velocities[i].y() - velocities[j].y();
      ++slot;
    }
  }
}

}  // namespace smarl::envs::contact
