#include "envs/line_landmarks.h"

#include <sstream>

#include "core/errors.h"
#include "envs/node_goal_sampler.h"

namespace smarl::envs {

Eigen::Vector2f sample_strip_landmark(core::Rng& rng, float area_size, float strip) {
  const float half = 0.5f * area_size, side = area_size - strip;
  Eigen::Vector2f q(uniform_float(rng, 0.0f, strip), uniform_float(rng, 0.0f, side));
  q += Eigen::Vector2f(-half, half - side);
  const int turns = static_cast<int>(rng.uniform_int(0, 4));
  for (int t = 0; t < turns; ++t) q = Eigen::Vector2f(-q.y(), q.x());
  return q + Eigen::Vector2f(half, half);
}

Eigen::Vector2f sample_point_apart(core::Rng& rng, float area_size, const Eigen::Vector2f& other,
                                   float min_dist, const char* what, int max_draws) {
  for (int draw = 0; draw < max_draws; ++draw) {
    const Eigen::Vector2f p(uniform_float(rng, 0.0f, area_size),
                            uniform_float(rng, 0.0f, area_size));
    if (!((p - other).norm() < min_dist)) return p;
  }
  std::ostringstream message;
  message << what << ": no point of the " << area_size << " x " << area_size << " area lies "
          << min_dist << " from the first landmark after " << max_draws
          << " draws; raise area_size or lower num_agents";
  throw core::Error(message.str());
}

}  // namespace smarl::envs
