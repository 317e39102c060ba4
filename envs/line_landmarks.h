// The landmark pair of the Line tasks (LidarLine, MPELine; spec/envs.md §6.4, §7.5): landmark 0 in
// a border strip of the arena, landmark 1 anywhere at least a minimum distance away.
#pragma once

#include <Eigen/Core>

#include "core/rng.h"

namespace smarl::envs {

// Landmark 0 (spec §6.4 step 2): q ~ U([0, strip) x [0, A - strip)), shifted by
// (-A/2, A/2 - (A - strip)), turned by a uniform multiple of 90 degrees (CCW about the arena
// centre) and shifted by (A/2, A/2). Turn 0 is the left strip x in [0, strip], y in [strip, A]; the
// four turns form a pinwheel along the border. Needs 0 <= strip <= A.
Eigen::Vector2f sample_strip_landmark(core::Rng& rng, float area_size, float strip);

// A point ~ U[0, A)^2 redrawn until it is at least min_dist from `other`. The reference redraws
// forever; after max_draws draws this throws a core::Error naming `what`.
Eigen::Vector2f sample_point_apart(core::Rng& rng, float area_size, const Eigen::Vector2f& other,
                                   float min_dist, const char* what, int max_draws = 100000);

}  // namespace smarl::envs
