#pragma once
// Wheel odometry (spec section 1): a robot integrates its commanded wheel travel into a pose in
// its own odometric frame, which starts at (0, 0, 0). With wheel noise on, the estimate drifts
// from the true pose.

#include "swarm/robot/types.h"

namespace swarm {

/// Point `p_robot` of the robot frame of `pose` (x forward, y left), in the odometric frame, m.
Vec2 to_odometric(const Pose& pose, const Vec2& p_robot);
/// Point `p_odometric` of the odometric frame, in the robot frame of `pose`, m.
Vec2 to_robot_frame(const Pose& pose, const Vec2& p_odometric);

/// Dead reckoning from wheel travel: exact arc integration of a differential drive.
class Odometry {
 public:
  /// Starts at (0, 0, 0) for wheels `wheel_base_m` apart (m, > 0).
  explicit Odometry(double wheel_base_m = 0.14) : wheel_base_m_(wheel_base_m) {}
  /// Integrates one step of wheel travel (m, as in SensorFrame::odometry_left_m/right_m);
  /// returns the path length of the robot centre over the step, m (>= 0).
  double integrate(double left_m, double right_m);
  /// Current pose estimate, odometric frame (m, rad in [-pi, pi]).
  const Pose& pose() const { return pose_; }
  /// Current position estimate, odometric frame, m.
  Vec2 position() const { return Vec2(pose_.x_m, pose_.y_m); }
  /// Path length of the robot centre since the start, m.
  double travelled_m() const { return travelled_m_; }
  /// Back to (0, 0, 0), nothing travelled.
  void reset();

 private:
  double wheel_base_m_;
  Pose pose_;
  double travelled_m_ = 0.0;
};

}  // namespace swarm
