#include "envs/rectangle.h"

#include <algorithm>
#include <cmath>

namespace smarl::envs {

std::array<Eigen::Vector2f, 4> Rectangle::corners() const {
  const float c = std::cos(theta), s = std::sin(theta);
  const float hw = 0.5f * width, hh = 0.5f * height;
  const std::array<Eigen::Vector2f, 4> local = {Eigen::Vector2f(hw, hh), Eigen::Vector2f(-hw, hh),
                                                Eigen::Vector2f(-hw, -hh),
                                                Eigen::Vector2f(hw, -hh)};
  std::array<Eigen::Vector2f, 4> out;
  for (int k = 0; k < 4; ++k) {
    out[k] = center + Eigen::Vector2f(c * local[k].x() - s * local[k].y(),
                                      s * local[k].x() + c * local[k].y());
  }
  return out;
}

bool Rectangle::inside(const Eigen::Vector2f& q, float r) const {
  const Eigen::Vector2f d = q - center;
  const float c = std::cos(theta), s = std::sin(theta);
  const float a = std::fabs(d.x() * c + d.y() * s) - 0.5f * width;
  const float b = std::fabs(d.x() * s - d.y() * c) - 0.5f * height;
  return (a < r && b < 0.0f) || (a < 0.0f && b < r) ||
         (a > 0.0f && b > 0.0f && std::sqrt(a * a + b * b) < r);
}

float Rectangle::raytrace(const Eigen::Vector2f& start, const Eigen::Vector2f& end) const {
  const auto p = corners();
  // Edges P0-P3, P1-P0, P2-P1, P3-P2, as in the reference.
  const std::array<std::pair<int, int>, 4> edges = {{{0, 3}, {1, 0}, {2, 1}, {3, 2}}};
  const float x1 = start.x(), y1 = start.y(), x2 = end.x(), y2 = end.y();
  float best = kNoHit;
  for (const auto& [from, to] : edges) {
    const float x3 = p[from].x(), y3 = p[from].y(), x4 = p[to].x(), y4 = p[to].y();
    float det = (x1 - x2) * (y4 - y3) - (y1 - y2) * (x4 - x3);
    // Exactly parallel edges give 0/0 in the reference (Q23); treat them as no hit.
    if (det == 0.0f) continue;
    const float mag = std::clamp(std::fabs(det), 1e-7f, 1e7f);
    det = det > 0.0f ? mag : -mag;
    const float alpha = ((y4 - y3) * (x1 - x3) - (x4 - x3) * (y1 - y3)) / det;
    const float beta = (-(y1 - y2) * (x1 - x3) + (x1 - x2) * (y1 - y3)) / det;
    if (alpha >= 0.0f && alpha <= 1.0f && beta >= 0.0f && beta <= 1.0f)
      best = std::min(best, alpha);
  }
  return best;
}

}  // namespace smarl::envs
