#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "swarm/control/controller.h"
#include "swarm/control/random_walk_controller.h"
#include "swarm/robot/geometry.h"

namespace {

/// A controller context for robot `id` of `kind`, run seed `seed`, default parameters.
swarm::ControllerContext context_for(swarm::RobotKind kind, std::uint64_t seed,
                                     swarm::RobotId id = 3) {
  swarm::ControllerContext context;
  context.robot_id = id;
  context.spec = swarm::default_robot_spec(kind);
  context.run_seed = seed;
  context.params = swarm::RandomWalkController().default_params();
  return context;
}

/// Wheel speeds of one command, for comparing sequences.
using Wheels = std::pair<double, double>;

/// Runs `steps` closed-loop steps: each frame carries the odometry of the previous command and
/// a neighbour that circles the robot, so every input path of the controller is exercised.
std::vector<Wheels> run(swarm::Controller& controller, int steps, double dt_s = 0.1) {
  std::vector<Wheels> out;
  swarm::ActuatorCommand last;
  for (int t = 0; t < steps; ++t) {
    swarm::SensorFrame frame;
    frame.robot_id = 3;
    frame.tick = static_cast<swarm::Tick>(t);
    frame.odometry_left_m = last.left_mps * dt_s;
    frame.odometry_right_m = last.right_mps * dt_s;
    frame.neighbours.push_back({7, 0.5 + 0.4 * std::sin(0.1 * t), swarm::wrap_angle(0.3 * t)});
    last = controller.step(frame);
    out.emplace_back(last.left_mps, last.right_mps);
  }
  return out;
}

/// Runs `steps` open-loop steps with empty frames (no odometry, nobody around).
std::vector<Wheels> run_still(swarm::Controller& controller, int steps) {
  std::vector<Wheels> out;
  for (int t = 0; t < steps; ++t) {
    swarm::SensorFrame frame;
    frame.tick = static_cast<swarm::Tick>(t);
    const swarm::ActuatorCommand command = controller.step(frame);
    out.emplace_back(command.left_mps, command.right_mps);
  }
  return out;
}

}  // namespace

// ---- registry ---------------------------------------------------------------------------------

TEST_CASE("registry creates the random_walk controller", "[registry]") {
  std::unique_ptr<swarm::Controller> controller = swarm::make_controller("random_walk");
  REQUIRE(controller != nullptr);
  CHECK(dynamic_cast<swarm::RandomWalkController*>(controller.get()) != nullptr);
  CHECK(swarm::state_of(controller->telemetry_spec(), controller->telemetry()) == "explore");
}

TEST_CASE("registry returns nullptr for unknown names", "[registry]") {
  CHECK(swarm::make_controller("") == nullptr);
  CHECK(swarm::make_controller("Random_Walk") == nullptr);
  CHECK(swarm::make_controller("no_such_controller") == nullptr);
}

TEST_CASE("registry lists every controller name sorted, each one constructible", "[registry]") {
  const std::vector<std::string> names = swarm::controller_names();
  CHECK(std::is_sorted(names.begin(), names.end()));
  CHECK(std::find(names.begin(), names.end(), "random_walk") != names.end());
  for (const std::string& name : names) CHECK(swarm::make_controller(name) != nullptr);
}

// ---- parameters -------------------------------------------------------------------------------

TEST_CASE("random_walk default parameters are exactly the documented keys", "[random_walk]") {
  const nlohmann::json params = swarm::RandomWalkController().default_params();
  const nlohmann::json expected = {
      {"tau_steps", 10},           {"rho", 0.0},
      {"weight_goal", 1.0},        {"weight_long_range", 1.0},
      {"weight_short_range", 3.0}, {"avoidance_range_m", 1.0},
      {"base_speed_mps", -1.0},    {"broadcast", true},
      {"message_bytes", 10},
  };
  CHECK(params == expected);
  CHECK(params.at("tau_steps").is_number_integer());
  CHECK(params.at("rho").is_number_float());
  CHECK(params.at("broadcast").is_boolean());
}

TEST_CASE("random_walk rejects a period below one step and rho outside 0 <= rho < 1",
          "[random_walk]") {
  swarm::RandomWalkController controller;
  auto context = context_for(swarm::RobotKind::kMarxbot, 1);
  context.params["tau_steps"] = 0;
  CHECK_THROWS_AS(controller.init(context), std::invalid_argument);
  context.params["tau_steps"] = 10;
  context.params["rho"] = 1.0;
  CHECK_THROWS_AS(controller.init(context), std::invalid_argument);
  context.params["rho"] = -0.1;
  CHECK_THROWS_AS(controller.init(context), std::invalid_argument);
}

TEST_CASE("random_walk fills missing parameters with their defaults", "[random_walk]") {
  swarm::RandomWalkController partial;
  auto context = context_for(swarm::RobotKind::kMarxbot, 5);
  swarm::RandomWalkController full;
  full.init(context);
  context.params = nlohmann::json::object();
  partial.init(context);
  CHECK(run(partial, 50) == run(full, 50));
}

// ---- broadcasting -----------------------------------------------------------------------------

TEST_CASE("random_walk broadcasts its step counter and id, little-endian", "[random_walk]") {
  swarm::RandomWalkController controller;
  controller.init(context_for(swarm::RobotKind::kMarxbot, 1, 0x01020304));
  swarm::SensorFrame frame;
  for (std::uint32_t t = 0; t < 300; ++t) {
    frame.tick = t;
    const swarm::ActuatorCommand command = controller.step(frame);
    REQUIRE(command.broadcast);
    REQUIRE(command.message.size() == 10);
    CHECK(command.robot_id == 0x01020304u);
    CHECK(command.tick == t);
    const std::vector<std::uint8_t> expected = {static_cast<std::uint8_t>(t & 0xff),
                                                static_cast<std::uint8_t>((t >> 8) & 0xff),
                                                0,
                                                0,
                                                0x04,
                                                0x03,
                                                0x02,
                                                0x01,
                                                0,
                                                0};
    CHECK(command.message == expected);
  }
}

TEST_CASE("random_walk never broadcasts more than the robot's payload", "[random_walk]") {
  for (int payload : {0, 1, 6, 8, 10, 64}) {
    auto context = context_for(swarm::RobotKind::kEpuck, 1, 9);
    context.spec.payload_bytes = payload;
    swarm::RandomWalkController controller;
    controller.init(context);
    const swarm::ActuatorCommand command = controller.step(swarm::SensorFrame{});
    INFO("payload " << payload);
    CHECK(static_cast<int>(command.message.size()) == std::min(payload, 10));
    CHECK(command.broadcast == (payload > 0));
  }
}

TEST_CASE("random_walk pads or cuts its message to message_bytes", "[random_walk]") {
  for (int bytes : {0, 4, 8, 10}) {
    auto context = context_for(swarm::RobotKind::kMarxbot, 1);
    context.params["message_bytes"] = bytes;
    swarm::RandomWalkController controller;
    controller.init(context);
    const swarm::ActuatorCommand command = controller.step(swarm::SensorFrame{});
    INFO("message_bytes " << bytes);
    CHECK(static_cast<int>(command.message.size()) == bytes);
    CHECK(command.broadcast == (bytes > 0));
  }
}

TEST_CASE("random_walk stays silent when broadcast is off", "[random_walk]") {
  auto context = context_for(swarm::RobotKind::kMarxbot, 1);
  context.params["broadcast"] = false;
  swarm::RandomWalkController controller;
  controller.init(context);
  const swarm::ActuatorCommand command = controller.step(swarm::SensorFrame{});
  CHECK_FALSE(command.broadcast);
  CHECK(command.message.empty());
}

// ---- motion -----------------------------------------------------------------------------------

TEST_CASE("random_walk commands stay within the robot's speed limits", "[random_walk]") {
  for (auto kind : {swarm::RobotKind::kMarxbot, swarm::RobotKind::kEpuck}) {
    swarm::RandomWalkController controller;
    auto context = context_for(kind, 17);
    context.params["rho"] = 0.5;
    controller.init(context);
    const double max = context.spec.max_speed_mps;
    for (const auto& [left, right] : run(controller, 500)) {
      REQUIRE(std::abs(left) <= max);
      REQUIRE(std::abs(right) <= max);
    }
  }
}

TEST_CASE("random_walk base_speed_mps overrides the robot's max speed", "[random_walk]") {
  auto context = context_for(swarm::RobotKind::kMarxbot, 2);
  context.params["base_speed_mps"] = 0.05;
  swarm::RandomWalkController controller;
  controller.init(context);
  for (const auto& [left, right] : run_still(controller, 100)) {
    REQUIRE(left <= 0.1 + 1e-12);
    REQUIRE(right <= 0.1 + 1e-12);
    REQUIRE(left + right == Approx(0.1));  // the law keeps the sum at 2 omega_b until clamping
  }
}

TEST_CASE("random_walk integrates its heading from wheel odometry", "[random_walk]") {
  swarm::RandomWalkController controller;
  const auto context = context_for(swarm::RobotKind::kMarxbot, 4);
  controller.init(context);
  swarm::SensorFrame frame;
  frame.odometry_left_m = 0.01;
  frame.odometry_right_m = 0.01 + 0.25 * context.spec.wheel_base_m;
  controller.step(frame);
  CHECK(controller.heading_rad() == Approx(0.25));
  controller.step(frame);
  CHECK(controller.heading_rad() == Approx(0.5));
  controller.reset();
  CHECK(controller.heading_rad() == 0.0);
}

TEST_CASE("random_walk turns away from an obstacle on its front-left proximity sensor",
          "[random_walk]") {
  auto context = context_for(swarm::RobotKind::kMarxbot, 6);
  context.params["weight_goal"] = 0.0;
  swarm::RandomWalkController controller;
  controller.init(context);
  swarm::SensorFrame frame;
  frame.proximity.resize(24);
  for (int i = 0; i < 24; ++i)
    frame.proximity[i].angle_rad = swarm::wrap_angle(2 * swarm::kPi * i / 24);
  frame.proximity[2].detected = true;  // 30 degrees left
  frame.proximity[2].distance_m = 0.02;
  const swarm::ActuatorCommand command = controller.step(frame);
  CHECK(command.left_mps > command.right_mps);  // turning right, away from the obstacle
}

TEST_CASE("random_walk renews its direction every tau for marXbot and 5 tau for e-puck",
          "[random_walk]") {
  // With no odometry and nobody around, the command only changes when the walk direction does.
  auto count_changes = [](swarm::RobotKind kind, bool only_off_block) {
    auto context = context_for(kind, 31);
    context.params["tau_steps"] = 2;
    swarm::RandomWalkController controller;
    controller.init(context);
    const std::vector<Wheels> wheels = run_still(controller, 400);
    int changes = 0;
    for (std::size_t t = 1; t < wheels.size(); ++t) {
      if (wheels[t] == wheels[t - 1]) continue;
      if (only_off_block && t % 10 == 0) continue;
      ++changes;
    }
    return changes;
  };
  // The e-puck renews every 10 steps: no change inside a block of 10, but some across blocks.
  CHECK(count_changes(swarm::RobotKind::kEpuck, true) == 0);
  CHECK(count_changes(swarm::RobotKind::kEpuck, false) > 0);
  // The marXbot renews every 2 steps: changes happen inside blocks of 10 too.
  CHECK(count_changes(swarm::RobotKind::kMarxbot, true) > 0);
}

// ---- determinism ------------------------------------------------------------------------------

TEST_CASE("random_walk output is deterministic: same seed, same commands", "[random_walk]") {
  for (auto kind : {swarm::RobotKind::kMarxbot, swarm::RobotKind::kEpuck}) {
    auto context = context_for(kind, 12345);
    context.params["rho"] = 0.5;
    swarm::RandomWalkController a;
    swarm::RandomWalkController b;
    a.init(context);
    b.init(context);
    CHECK(run(a, 300) == run(b, 300));
  }
}

TEST_CASE("random_walk output differs for another run seed or another robot id", "[random_walk]") {
  swarm::RandomWalkController a;
  swarm::RandomWalkController b;
  swarm::RandomWalkController c;
  a.init(context_for(swarm::RobotKind::kMarxbot, 12345, 3));
  b.init(context_for(swarm::RobotKind::kMarxbot, 12346, 3));
  c.init(context_for(swarm::RobotKind::kMarxbot, 12345, 4));
  const std::vector<Wheels> reference = run(a, 300);
  CHECK(run(b, 300) != reference);
  CHECK(run(c, 300) != reference);
}

TEST_CASE("random_walk reset reproduces the same command sequence", "[random_walk]") {
  auto context = context_for(swarm::RobotKind::kEpuck, 77);
  context.params["rho"] = 0.5;
  swarm::RandomWalkController controller;
  controller.init(context);
  const std::vector<Wheels> first = run(controller, 250);
  controller.reset();
  CHECK(run(controller, 250) == first);
  // init() again with the same context is the same restart.
  controller.init(context);
  CHECK(run(controller, 250) == first);
}
