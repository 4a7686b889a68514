#pragma once
// Uniform grid over 2-D points for neighbour queries that are not quadratic in the point count.
// Shared by the comm model and the world's sensor models.

#include <algorithm>
#include <cmath>
#include <vector>

#include "swarm/robot/types.h"

namespace swarm {

/// A counting sort of point indices by cell. The cell count is capped at 4n + 64 (cells grow
/// instead), so memory stays linear in the point count even on an unbounded plane.
class SpatialGrid {
 public:
  /// Rebuilds the grid over `points` with cells at least `min_cell_m` wide, metres; points
  /// with a non-finite coordinate are left out.
  void build(const std::vector<Vec2>& points, double min_cell_m) {
    const std::size_t n = points.size();
    min_x_ = min_y_ = INFINITY;
    double max_x = -INFINITY, max_y = -INFINITY;
    for (const Vec2& p : points) {
      if (!p.allFinite()) continue;
      min_x_ = std::min(min_x_, p.x());
      min_y_ = std::min(min_y_, p.y());
      max_x = std::max(max_x, p.x());
      max_y = std::max(max_y, p.y());
    }
    if (!(max_x >= min_x_)) min_x_ = min_y_ = max_x = max_y = 0.0;  // no finite point
    const double max_cells = 4.0 * static_cast<double>(n) + 64.0;
    cell_m_ = std::max(min_cell_m, 1e-6);
    while ((std::floor((max_x - min_x_) / cell_m_) + 1) *
               (std::floor((max_y - min_y_) / cell_m_) + 1) >
           max_cells) {
      cell_m_ *= 2.0;
    }
    nx_ = static_cast<int>(std::floor((max_x - min_x_) / cell_m_)) + 1;
    ny_ = static_cast<int>(std::floor((max_y - min_y_) / cell_m_)) + 1;

    cell_of_.assign(n, -1);
    start_.assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_) + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (!points[i].allFinite()) continue;
      const int c = cell_index(cell_x(points[i].x()), cell_y(points[i].y()));
      cell_of_[i] = c;
      ++start_[static_cast<std::size_t>(c) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    members_.resize(static_cast<std::size_t>(start_.back()));
    fill_.assign(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      if (cell_of_[i] < 0) continue;
      members_[static_cast<std::size_t>(fill_[static_cast<std::size_t>(cell_of_[i])]++)] =
          static_cast<int>(i);
    }
  }

  /// Calls f(point index) for every point in the cells overlapping [x0, x1] x [y0, y1], in
  /// ascending index within a cell; callers filter by exact distance.
  template <typename F>
  void for_each_in_box(double x0, double y0, double x1, double y1, F&& f) const {
    const int cx0 = cell_x(x0), cx1 = cell_x(x1), cy0 = cell_y(y0), cy1 = cell_y(y1);
    for (int cy = cy0; cy <= cy1; ++cy) {
      for (int cx = cx0; cx <= cx1; ++cx) {
        const std::size_t c = static_cast<std::size_t>(cell_index(cx, cy));
        for (int k = start_[c]; k < start_[c + 1]; ++k) f(members_[static_cast<std::size_t>(k)]);
      }
    }
  }

  /// Calls f(point index) for every point that may lie within `radius` of `p` (a superset).
  template <typename F>
  void for_each_near(const Vec2& p, double radius, F&& f) const {
    for_each_in_box(p.x() - radius, p.y() - radius, p.x() + radius, p.y() + radius, f);
  }

 private:
  int clamp_cell(double v, int n) const {
    if (!(v > 0.0)) return 0;  // also catches NaN
    return v >= n - 1 ? n - 1 : static_cast<int>(v);
  }
  int cell_x(double x) const { return clamp_cell(std::floor((x - min_x_) / cell_m_), nx_); }
  int cell_y(double y) const { return clamp_cell(std::floor((y - min_y_) / cell_m_), ny_); }
  int cell_index(int cx, int cy) const { return cy * nx_ + cx; }

  double min_x_ = 0.0, min_y_ = 0.0, cell_m_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<int> cell_of_;  // per point, -1 when left out
  std::vector<int> start_;    // per cell, first slot in members_ (plus one past the end)
  std::vector<int> fill_;     // build cursor per cell
  std::vector<int> members_;  // point indices sorted by cell
};

}  // namespace swarm
