#include "envs/mpe/mpe_sampling.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "envs/node_goal_sampler.h"

namespace smarl::envs::mpe {

int max_points_apart(float side_x, float side_y, float min_dist) {
  const double x = side_x, y = side_y, d = min_dist;
  const double bound = 2.0 * x * y / (std::sqrt(3.0) * d * d) + (x + y) / d + 1.0;
  return bound > 1e9 ? 1000000000 : static_cast<int>(std::floor(bound));
}

void check_packable(int count, float side_x, float side_y, float min_dist,
                    const std::string& env_id, const std::string& path) {
  const int most = max_points_apart(side_x, side_y, min_dist);
  if (count <= most) return;
  std::ostringstream message;
  message << env_id << " cannot place " << count << " agents (and as many goals) " << min_dist
          << " apart in its " << side_x << " x " << side_y << " sampling area: at most " << most
          << " fit; lower num_agents or raise area_size";
  throw core::ConfigError(path, message.str());
}

namespace {
bool within(const std::vector<Eigen::Vector2f>& points, const Eigen::Vector2f& q, float d) {
  for (const auto& p : points) {
    const float dx = p.x() - q.x(), dy = p.y() - q.y();
    if (std::sqrt(dx * dx + dy * dy) <= d) return true;
  }
  return false;
}
}  // namespace

std::vector<Eigen::Vector2f> sample_disc_obstacles(core::Rng& rng, const MpeParams& p,
                                                   const std::vector<Eigen::Vector2f>& agents,
                                                   const std::vector<Eigen::Vector2f>& targets,
                                                   const std::string& env_id, int max_draws) {
  const float r = p.car_radius, a = p.area_size, lo = 3.0f * r, hi = a - 3.0f * r;
  SMARL_CHECK(lo < hi, "the obstacle box [3r, A - 3r] is empty");
  std::vector<Eigen::Vector2f> out;
  out.reserve(p.num_obstacles);
  for (int k = 0; k < p.num_obstacles; ++k) {
    Eigen::Vector2f o(uniform_float(rng, 0.0f, a), uniform_float(rng, 0.0f, a));
    for (int draw = 1;; ++draw) {
      const bool inside_box = o.x() >= lo && o.x() <= hi && o.y() >= lo && o.y() <= hi;
      if (inside_box && !within(agents, o, r + p.obstacle_radius) &&
          !within(targets, o, 2.0f * r + p.obstacle_radius)) {
        break;
      }
      if (draw >= max_draws) {
        std::ostringstream message;
        message << env_id << " reset could not place obstacle " << k << " of " << p.num_obstacles
                << " clear of the agents and goals after " << max_draws
                << " draws; lower num_obstacles, obstacle_radius or num_agents";
        throw core::Error(message.str());
      }
      o = Eigen::Vector2f(uniform_float(rng, lo, hi), uniform_float(rng, lo, hi));
    }
    out.push_back(o);
  }
  return out;
}

}  // namespace smarl::envs::mpe
