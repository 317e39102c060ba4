#include "envs/contact/contact_render.h"

#include <algorithm>
#include <cmath>

namespace smarl::envs::contact {

void shift_scene(RenderScene& scene, float half) {
  const Eigen::Vector2f shift(half, half);
  scene.area_size = 2.0f * half;
  for (auto& polygon : scene.polygons) {
    for (auto& p : polygon.points) p += shift;
  }
  for (auto& s : scene.segments) {
    s.from += shift;
    s.to += shift;
  }
  for (auto& p : scene.points) p.at += shift;
  for (auto& d : scene.discs) d.center += shift;
}

std::vector<Eigen::Vector2f> wedge(const Eigen::Vector2f& center, float radius, float from_angle,
                                   float to_angle) {
  constexpr int kSegments = 32;
  std::vector<Eigen::Vector2f> points = {center};
  for (int k = 0; k <= kSegments; ++k) {
    const float a = from_angle + (to_angle - from_angle) * k / kSegments;
    points.push_back(center + radius * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  return points;
}

std::vector<Eigen::Vector2f> box_corners(const Eigen::Vector2f& center, const Eigen::Vector2f& half,
                                         float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  std::vector<Eigen::Vector2f> out;
  for (const auto& local :
       {Eigen::Vector2f(half.x(), half.y()), Eigen::Vector2f(-half.x(), half.y()),
        Eigen::Vector2f(-half.x(), -half.y()), Eigen::Vector2f(half.x(), -half.y())}) {
    out.push_back(center +
                  Eigen::Vector2f(c * local.x() - s * local.y(), s * local.x() + c * local.y()));
  }
  return out;
}

Color tab10(int index, double alpha) {
  static const unsigned kRgb[10] = {0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd,
                                    0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22, 0x17becf};
  const unsigned rgb = kRgb[((index % 10) + 10) % 10];
  return Color{((rgb >> 16) & 0xff) / 255.0, ((rgb >> 8) & 0xff) / 255.0, (rgb & 0xff) / 255.0,
               alpha};
}

}  // namespace smarl::envs::contact
