#include "envs/neighbor_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace smarl::envs {

namespace {
float distance(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  const float dx = a.x() - b.x(), dy = a.y() - b.y();
  return std::sqrt(dx * dx + dy * dy);
}

// Keeps the k smallest neighbours in `out` (a max-heap by operator<).
void offer(std::vector<Neighbor>& out, int k, const Neighbor& candidate) {
  if (static_cast<int>(out.size()) < k) {
    out.push_back(candidate);
    std::push_heap(out.begin(), out.end());
  } else if (candidate < out.front()) {
    std::pop_heap(out.begin(), out.end());
    out.back() = candidate;
    std::push_heap(out.begin(), out.end());
  }
}
}  // namespace

void NeighborGrid::build(const std::vector<Eigen::Vector2f>& points, float cell_size) {
  SMARL_CHECK(cell_size > 0.0f, "cell_size must be positive, got " << cell_size);
  points_ = &points;
  const int n = static_cast<int>(points.size());
  Eigen::Vector2f lo = Eigen::Vector2f::Zero(), hi = Eigen::Vector2f::Zero();
  if (n > 0) {
    lo = hi = points[0];
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  origin_ = lo;
  const Eigen::Vector2f extent = hi - lo;
  cell_ = cell_size;
  const double max_cells = 2.0 * std::max(n, 1) + 1.0;
  auto cells_for = [&](float cell) {
    return (std::floor(extent.x() / cell) + 1.0) * (std::floor(extent.y() / cell) + 1.0);
  };
  while (cells_for(cell_) > max_cells) cell_ *= 1.5f;
  nx_ = static_cast<int>(std::floor(extent.x() / cell_)) + 1;
  ny_ = static_cast<int>(std::floor(extent.y() / cell_)) + 1;

  cell_start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
  point_cell_.resize(n);
  for (int i = 0; i < n; ++i) {
    int cx, cy;
    cell_of(points[i], cx, cy);
    point_cell_[i] = cy * nx_ + cx;
    ++cell_start_[point_cell_[i] + 1];
  }
  for (size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  order_.resize(n);
  cursor_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (int i = 0; i < n; ++i) order_[cursor_[point_cell_[i]]++] = i;
}

void NeighborGrid::cell_of(const Eigen::Vector2f& q, int& cx, int& cy) const {
  cx = std::clamp(static_cast<int>(std::floor((q.x() - origin_.x()) / cell_)), 0, nx_ - 1);
  cy = std::clamp(static_cast<int>(std::floor((q.y() - origin_.y()) / cell_)), 0, ny_ - 1);
}

void NeighborGrid::k_nearest(const Eigen::Vector2f& q, int k, float max_distance, int exclude,
                             std::vector<Neighbor>& out) const {
  out.clear();
  if (k <= 0 || points_ == nullptr || points_->empty()) return;
  const auto& points = *points_;
  int cx, cy;
  cell_of(q, cx, cy);
  const float inf = std::numeric_limits<float>::infinity();
  for (int ring = 0;; ++ring) {
    const int x0 = cx - ring, x1 = cx + ring, y0 = cy - ring, y1 = cy + ring;
    for (int y = std::max(y0, 0); y <= std::min(y1, ny_ - 1); ++y) {
      const bool edge_row = (y == y0 || y == y1);
      for (int x = std::max(x0, 0); x <= std::min(x1, nx_ - 1); ++x) {
        if (!edge_row && x != x0 && x != x1) continue;  // only the ring's border cells
        const int c = y * nx_ + x;
        for (int s = cell_start_[c]; s < cell_start_[c + 1]; ++s) {
          const int j = order_[s];
          if (j == exclude) continue;
          const float d = distance(q, points[j]);
          if (d < max_distance) offer(out, k, Neighbor{d, j});
        }
      }
    }
    // Every point outside the rings visited so far is at least `bound` away from q. The slack
    // covers float rounding in the cell assignment of points near a cell border.
    const bool open_left = x0 > 0, open_right = x1 < nx_ - 1;
    const bool open_bottom = y0 > 0, open_top = y1 < ny_ - 1;
    if (!open_left && !open_right && !open_bottom && !open_top) break;
    float bound = inf;
    if (open_left) bound = std::min(bound, q.x() - (origin_.x() + x0 * cell_));
    if (open_right) bound = std::min(bound, (origin_.x() + (x1 + 1) * cell_) - q.x());
    if (open_bottom) bound = std::min(bound, q.y() - (origin_.y() + y0 * cell_));
    if (open_top) bound = std::min(bound, (origin_.y() + (y1 + 1) * cell_) - q.y());
    bound -= 1e-4f * cell_;
    if (bound >= max_distance) break;
    if (static_cast<int>(out.size()) == k && out.front().distance < bound) break;
  }
  std::sort(out.begin(), out.end());
}

void brute_force_k_nearest(const std::vector<Eigen::Vector2f>& points, const Eigen::Vector2f& q,
                           int k, float max_distance, int exclude, std::vector<Neighbor>& out) {
  out.clear();
  for (int j = 0; j < static_cast<int>(points.size()); ++j) {
    if (j == exclude) continue;
    const float d = distance(q, points[j]);
    if (d < max_distance) out.push_back(Neighbor{d, j});
  }
  std::sort(out.begin(), out.end());
  if (static_cast<int>(out.size()) > k) out.resize(std::max(k, 0));
}

}  // namespace smarl::envs
