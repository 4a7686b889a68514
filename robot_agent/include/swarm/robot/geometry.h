#pragma once
// Small geometric helpers shared by sensors, comm model and controllers.

#include <cmath>

#include "swarm/robot/types.h"

namespace swarm {

constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to [-pi, pi], radians.
inline double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

/// Range and bearing of world point `p` seen from `pose` (bearing in the pose's frame).
inline void range_bearing(const Pose& pose, double px, double py, double& range, double& bearing) {
  const double dx = px - pose.x_m, dy = py - pose.y_m;
  range = std::hypot(dx, dy);
  bearing = wrap_angle(std::atan2(dy, dx) - pose.theta_rad);
}

/// Distance from point p to segment [a, b].
inline double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  return (a + t * ab - p).norm();
}

}  // namespace swarm
