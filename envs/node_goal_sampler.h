// The reference's reset sampler `get_node_goal_rng` (spec/envs.md §3): agents and goals by
// sequential rejection sampling, each set pairwise more than min_dist apart, outside obstacles
// inflated by min_dist / 2, with a restart after 1024 failed draws.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/rng.h"
#include "envs/rectangle.h"

namespace smarl::envs {

// A float uniform in [lo, hi): the double draw rounded to float, kept below hi.
float uniform_float(core::Rng& rng, float lo, float hi);

struct NodeGoalSampling {
  int num = 0;          // n agents and n goals
  float side_x = 1.5f;  // sampling box [0, side_x) x [0, side_y)
  float side_y = 1.5f;
  float min_dist = 0.11f;  // strict: a candidate within min_dist of another is redrawn
  int max_iter = 1024;     // failed draws of one candidate before a restart
  // The reference restarts forever when the arena cannot hold the agents; we give up with a
  // core::Error after this many restarts (a deviation that turns a hang into a message).
  int max_restarts = 200;
};

struct NodesAndGoals {
  std::vector<Eigen::Vector2f> nodes;  // [n]
  std::vector<Eigen::Vector2f> goals;  // [n]
};

// Reproduces the reference's quirks (Q02): every candidate is also kept more than min_dist from
// (0, 0), because the reference compares against the not-yet-filled zero rows; agents are not
// separated from goals.
NodesAndGoals sample_nodes_and_goals(core::Rng& rng, const NodeGoalSampling& sampling,
                                     const std::vector<Rectangle>& obstacles);

}  // namespace smarl::envs
