#include "envs/node_goal_sampler.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"

namespace smarl::envs {

float uniform_float(core::Rng& rng, float lo, float hi) {
  const float x = static_cast<float>(rng.uniform(lo, hi));
  return x < hi ? x : std::nextafter(hi, lo);
}

namespace {
// True if q is more than min_dist from every placed point and from the origin (see header).
bool separated(const std::vector<Eigen::Vector2f>& placed, int count, const Eigen::Vector2f& q,
               float min_dist) {
  if (!(q.norm() > min_dist)) return false;
  for (int j = 0; j < count; ++j) {
    const float dx = placed[j].x() - q.x(), dy = placed[j].y() - q.y();
    if (!(std::sqrt(dx * dx + dy * dy) > min_dist)) return false;
  }
  return true;
}

bool clear_of(const std::vector<Rectangle>& obstacles, const Eigen::Vector2f& q, float r) {
  for (const auto& o : obstacles) {
    if (o.inside(q, r)) return false;
  }
  return true;
}
}  // namespace

NodesAndGoals sample_nodes_and_goals(core::Rng& rng, const NodeGoalSampling& s,
                                     const std::vector<Rectangle>& obstacles) {
  SMARL_CHECK(s.num >= 0, "num must be >= 0");
  NodesAndGoals out;
  out.nodes.assign(s.num, Eigen::Vector2f::Zero());
  out.goals.assign(s.num, Eigen::Vector2f::Zero());
  const float inflate = 0.5f * s.min_dist;
  auto draw = [&] {
    return Eigen::Vector2f(uniform_float(rng, 0.0f, s.side_x), uniform_float(rng, 0.0f, s.side_y));
  };
  for (int restart = 0; restart <= s.max_restarts; ++restart) {
    bool failed = false;
    for (int id = 0; id < s.num && !failed; ++id) {
      Eigen::Vector2f node = draw();
      int iter = 0;
      while (!(separated(out.nodes, id, node, s.min_dist) && clear_of(obstacles, node, inflate))) {
        if (++iter >= s.max_iter) break;
        node = draw();
      }
      if (iter >= s.max_iter) failed = true;
      Eigen::Vector2f goal = draw();
      int goal_iter = 0;
      auto goal_ok = [&](const Eigen::Vector2f& g) {
        return separated(out.goals, id, g, s.min_dist) && clear_of(obstacles, g, inflate) &&
               g.x() >= 0.0f && g.y() >= 0.0f && g.x() <= s.side_x && g.y() <= s.side_x;
      };
      while (!goal_ok(goal)) {
        if (++goal_iter >= s.max_iter) break;
        goal = draw();
      }
      if (goal_iter >= s.max_iter) failed = true;
      out.nodes[id] = node;
      out.goals[id] = goal;
    }
    if (!failed) return out;
  }
  std::ostringstream message;
  message << "reset could not place " << s.num << " agents and goals " << s.min_dist
          << " apart in a " << s.side_x << " x " << s.side_y << " area after " << s.max_restarts
          << " restarts; raise area_size or lower num_agents / num_obstacles";
  throw core::Error(message.str());
}

}  // namespace smarl::envs
