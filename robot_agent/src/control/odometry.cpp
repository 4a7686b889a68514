#include "swarm/control/odometry.h"

#include <cmath>

#include "swarm/robot/geometry.h"

namespace swarm {

Vec2 to_odometric(const Pose& pose, const Vec2& p_robot) {
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  return Vec2(pose.x_m + c * p_robot.x() - s * p_robot.y(),
              pose.y_m + s * p_robot.x() + c * p_robot.y());
}

Vec2 to_robot_frame(const Pose& pose, const Vec2& p_odometric) {
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  const double dx = p_odometric.x() - pose.x_m, dy = p_odometric.y() - pose.y_m;
  return Vec2(c * dx + s * dy, -s * dx + c * dy);
}

double Odometry::integrate(double left_m, double right_m) {
  if (!(wheel_base_m_ > 0.0)) return 0.0;
  const double ds = 0.5 * (left_m + right_m);
  const double dtheta = (right_m - left_m) / wheel_base_m_;
  // Along the chord of the arc: length 2 (ds / dtheta) sin(dtheta / 2), at the mid heading.
  const double chord = std::abs(dtheta) > 1e-9 ? 2.0 * ds / dtheta * std::sin(0.5 * dtheta) : ds;
  const double mid = pose_.theta_rad + 0.5 * dtheta;
  pose_.x_m += chord * std::cos(mid);
  pose_.y_m += chord * std::sin(mid);
  pose_.theta_rad = wrap_angle(pose_.theta_rad + dtheta);
  travelled_m_ += std::abs(ds);
  return std::abs(ds);
}

void Odometry::reset() {
  pose_ = Pose{};
  travelled_m_ = 0.0;
}

}  // namespace swarm
