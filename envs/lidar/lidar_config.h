// Configuration of the LiDAR env family (spec/envs.md §1, §6.1). The defaults are the reference's
// PARAMS as make_env resolves them; max_neighbors is ours (the reference connects every pair within
// comm_radius, which our dense K slots cap; with num_agents - 1 <= max_neighbors the graph equals
// the reference's).
#pragma once

#include "core/config.h"

namespace smarl::envs::lidar {

// kMinAgents / kMaxAgents bound num_agents (LidarLine needs 2..7, spec Q08).
template <int kMinAgents, int kMaxAgents>
struct LidarConfigT {
  int num_agents = 3;
  int num_obstacles = 3;          // n_obs: random rectangles
  int n_rays = 32;                // LiDAR beams per agent
  double area_size = 1.5;         // A: the arena is [0, A]^2
  double comm_radius = 0.5;       // R_c, also the LiDAR range
  int max_neighbors = 16;         // agent-agent slots per agent (nearest kept)
  bool full_observation = false;  // R_c = 10 x default area (15), as make_env does
  int max_steps = 128;            // T
  // The x, y columns of every node's features: absolute coordinates, as the reference (spec/envs.md
  // §6.1); false zeroes them, so positions reach the networks only as the edges' differences and a
  // policy cannot depend on where in the arena it is (docs/deviations.md; the scalability study's
  // arenas grow with N).
  bool absolute_positions = true;
  // > 0: the position part p_i - g of every agent-goal edge scaled to at most this norm, its
  // direction kept (docs/deviations.md); 0: unclipped, as the reference (spec/envs.md §6.2). An
  // arena grown with N at constant density puts an agent's own goal (LidarTarget) up to sqrt(N / n)
  // times farther than in training; the clip keeps that edge in the trained range. Meant with
  // absolute_positions false: otherwise the goal's and agent's node features still carry them.
  double goal_edge_clip = 0.0;

  template <class V>
  void visit(V& v) {
    v("num_agents", num_agents, core::Range<int>{kMinAgents, kMaxAgents});
    v("num_obstacles", num_obstacles, core::Range<int>{0, 100000});
    v("n_rays", n_rays, core::Range<int>{8, 4096});
    v("area_size", area_size, core::Range<double>{0.1, 1e4});
    v("comm_radius", comm_radius, core::Range<double>{0.11, 1e4});
    v("max_neighbors", max_neighbors, core::Range<int>{1, 100000});
    v("full_observation", full_observation);
    v("max_steps", max_steps, core::Range<int>{1, 1000000});
    v("absolute_positions", absolute_positions);
    v("goal_edge_clip", goal_edge_clip, core::Range<double>{0.0, 1e4});
  }
};

using LidarConfig = LidarConfigT<1, 1000000>;
using LidarLineConfig = LidarConfigT<2, 7>;

}  // namespace smarl::envs::lidar
