#include <catch2/catch.hpp>

#include "swarm/robot/robot_spec.h"

using swarm::RobotKind;

TEST_CASE("robot kind names round-trip and unknown names are rejected", "[robot_spec]") {
  CHECK(swarm::to_string(RobotKind::kMarxbot) == "marxbot");
  CHECK(swarm::to_string(RobotKind::kEpuck) == "epuck");
  CHECK(swarm::robot_kind_from_string("marxbot") == RobotKind::kMarxbot);
  CHECK(swarm::robot_kind_from_string("epuck") == RobotKind::kEpuck);
  CHECK_FALSE(swarm::robot_kind_from_string("e-puck").has_value());
  CHECK_FALSE(swarm::robot_kind_from_string("").has_value());
}

TEST_CASE("marXbot defaults follow spec section 1", "[robot_spec]") {
  const swarm::RobotSpec spec = swarm::default_robot_spec(RobotKind::kMarxbot);
  CHECK(spec.kind == RobotKind::kMarxbot);
  CHECK(spec.radius_m == Approx(0.085));
  CHECK(spec.height_m == Approx(0.17));
  CHECK(spec.wheel_base_m == Approx(0.14));
  CHECK(spec.max_speed_mps == Approx(0.30));
  CHECK(spec.mass_kg == Approx(2.0));
  CHECK(spec.proximity_count == 24);
  CHECK(spec.proximity_range_m == Approx(0.10));
  CHECK(spec.rab_range_m == Approx(1.0));
  CHECK(spec.message_range_m == Approx(0.7));
  CHECK(spec.payload_bytes == 10);
  CHECK(spec.camera_range_m == Approx(1.0));
  CHECK(spec.has_gripper);
  CHECK(spec.wheel_noise_sigma == Approx(0.05));
}

TEST_CASE("e-puck defaults follow spec section 1", "[robot_spec]") {
  const swarm::RobotSpec spec = swarm::default_robot_spec(RobotKind::kEpuck);
  CHECK(spec.kind == RobotKind::kEpuck);
  CHECK(spec.radius_m == Approx(0.037));
  CHECK(spec.height_m == Approx(0.045));
  CHECK(spec.wheel_base_m == Approx(0.053));
  CHECK(spec.max_speed_mps == Approx(0.10));
  CHECK(spec.mass_kg == Approx(0.2));
  CHECK(spec.proximity_count == 8);
  CHECK(spec.proximity_range_m == Approx(0.10));
  CHECK(spec.rab_range_m == Approx(1.0));
  CHECK(spec.message_range_m == Approx(0.2));
  CHECK(spec.payload_bytes == 10);
  CHECK(spec.camera_range_m == 0.0);
  CHECK_FALSE(spec.has_gripper);
  CHECK(spec.wheel_noise_sigma == Approx(0.05));
}
