// Reset sampling of the MPE family beyond get_node_goal_rng (envs/node_goal_sampler.h): the
// random disc obstacles of Target, Spread, Formation and Line (spec §7.1), and a packing bound
// that turns configurations no sampler can satisfy into a ConfigError at construction.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rng.h"
#include "envs/mpe/mpe_task.h"

namespace smarl::envs::mpe {

// The most points that fit in [0, side_x] x [0, side_y] more than min_dist apart, bounded from
// above by Groemer's inequality: 2 side_x side_y / (sqrt(3) min_dist^2) + (side_x + side_y) /
// min_dist + 1. A count above it is infeasible for any sampler.
int max_points_apart(float side_x, float side_y, float min_dist);

// Throws core::ConfigError at `path` ("env.num_agents") when `count` points cannot lie min_dist
// apart in the sampling box of `env_id`.
void check_packable(int count, float side_x, float side_y, float min_dist,
                    const std::string& env_id, const std::string& path);

// The reference's obstacle loop (spec §7.1): obstacle k's first candidate ~ U[0, A)^2, later ones
// ~ U[3r, A - 3r)^2, redrawn while it lies within r + R_o of an agent, within 2r + R_o of a reward
// point, or outside [3r, A - 3r]^2. Obstacles may overlap each other. The reference redraws
// forever; after max_draws draws for one obstacle this throws a core::Error naming `env_id`.
// Needs A > 6r. agents: [N] positions; targets: the reward points.
std::vector<Eigen::Vector2f> sample_disc_obstacles(core::Rng& rng, const MpeParams& params,
                                                   const std::vector<Eigen::Vector2f>& agents,
                                                   const std::vector<Eigen::Vector2f>& targets,
                                                   const std::string& env_id,
                                                   int max_draws = 100000);

}  // namespace smarl::envs::mpe
