#pragma once
// Physical description of a robot kind (spec section 1), shared by simulator and controllers.

#include <optional>
#include <string>

namespace swarm {

/// Supported robot kinds.
enum class RobotKind { kMarxbot, kEpuck };

/// Scenario name of a robot kind ("marxbot", "epuck").
std::string to_string(RobotKind kind);
/// Parses "marxbot" / "epuck"; empty when unknown.
std::optional<RobotKind> robot_kind_from_string(const std::string& name);

/// Body, drive and sensor parameters of one robot kind; every field is a scenario parameter.
struct RobotSpec {
  RobotKind kind = RobotKind::kMarxbot;  ///< which robot
  double radius_m = 0.085;               ///< body radius, m
  double height_m = 0.17;                ///< body height, m
  double wheel_base_m = 0.14;            ///< distance between the wheels, m
  double max_speed_mps = 0.30;           ///< maximum wheel speed, m/s
  double mass_kg = 2.0;                  ///< body mass, kg
  int proximity_count = 24;              ///< number of proximity sensors in the ring
  double proximity_range_m = 0.10;       ///< proximity range from the body surface, m
  double rab_range_m = 1.0;              ///< range-and-bearing sensing range (neighbours), m
  double message_range_m = 0.7;          ///< range-and-bearing messaging range, m
  int payload_bytes = 10;                ///< message payload limit, bytes
  double camera_range_m = 1.0;           ///< camera blob range, m (0 = no camera)
  bool has_gripper = true;               ///< the robot has a gripper
  double wheel_noise_sigma = 0.05;       ///< sigma of the multiplicative wheel noise N(1, sigma)
};

/// Spec section 1 defaults for a robot kind.
RobotSpec default_robot_spec(RobotKind kind);

}  // namespace swarm
