#include "swarm/control/random_walk_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "swarm/robot/geometry.h"

namespace swarm {

namespace {

/// Appends `value` to `bytes` as 4 bytes, little-endian.
void append_u32_le(std::vector<std::uint8_t>& bytes, std::uint32_t value) {
  for (int shift = 0; shift < 32; shift += 8) {
    bytes.push_back(static_cast<std::uint8_t>((value >> shift) & 0xffu));
  }
}

}  // namespace

std::vector<ParamSpec> RandomWalkController::parameters() const {
  std::vector<ParamSpec> p = navigation_parameters();
  p.push_back(flag_param("broadcast", true,
                         "broadcast each step the step count and the robot id (uint32 LE each)"));
  p.push_back(integer_param("message_bytes", 10, 0, 64, "bytes",
                            "message length, zero-padded or cut (never past the payload size)"));
  return p;
}

TelemetrySpec RandomWalkController::telemetry_spec() const {
  TelemetrySpec spec;
  spec.states = {"explore"};
  spec.odometry = true;
  return spec;
}

void RandomWalkController::init(const ControllerContext& context) {
  context_ = context;
  nlohmann::json params = default_params();
  if (context.params.is_object()) params.update(context.params);

  const int tau_steps = params.at("tau_steps").get<int>();
  const double rho = params.at("rho").get<double>();
  if (tau_steps < 1) throw std::invalid_argument("random_walk: tau_steps must be >= 1");
  if (!(rho >= 0.0 && rho < 1.0)) throw std::invalid_argument("random_walk: rho must be in [0, 1)");
  const int period_steps = context.spec.kind == RobotKind::kEpuck ? 5 * tau_steps : tau_steps;
  walk_ = RandomWalk(period_steps, rho);

  weights_.goal = params.at("weight_goal").get<double>();
  weights_.long_range = params.at("weight_long_range").get<double>();
  weights_.short_range = params.at("weight_short_range").get<double>();
  avoidance_range_m_ = params.at("avoidance_range_m").get<double>();
  broadcast_ = params.at("broadcast").get<bool>();
  message_bytes_ = params.at("message_bytes").get<int>();
  if (message_bytes_ < 0) throw std::invalid_argument("random_walk: message_bytes must be >= 0");

  law_ = default_wheel_law(context.spec);
  const double base_speed_mps = params.at("base_speed_mps").get<double>();
  if (base_speed_mps >= 0.0) law_.base_speed_mps = base_speed_mps;

  reset();
}

ActuatorCommand RandomWalkController::step(const SensorFrame& frame) {
  if (context_.spec.wheel_base_m > 0.0) {
    const double dtheta =
        (frame.odometry_right_m - frame.odometry_left_m) / context_.spec.wheel_base_m;
    const double mid = heading_rad_ + 0.5 * dtheta;
    const double ds = 0.5 * (frame.odometry_left_m + frame.odometry_right_m);
    x_m_ += ds * std::cos(mid);
    y_m_ += ds * std::sin(mid);
    heading_rad_ = wrap_angle(heading_rad_ + dtheta);
  }

  const Vec2 goal = walk_.step(rng_, heading_rad_);
  const Vec2 long_range = long_range_avoidance(frame.neighbours, avoidance_range_m_);
  const Vec2 short_range = short_range_avoidance(frame.proximity, context_.spec.proximity_range_m);
  const auto [left_mps, right_mps] =
      wheel_speeds(direction_vector(goal, long_range, short_range, weights_), law_);

  ActuatorCommand command;
  command.robot_id = context_.robot_id;
  command.tick = frame.tick;
  command.left_mps = left_mps;
  command.right_mps = right_mps;
  if (broadcast_) {
    append_u32_le(command.message, steps_taken_);
    append_u32_le(command.message, context_.robot_id);
    // Zero-padded (or cut) to message_bytes, never past the payload limit.
    const int limit = std::max(0, std::min(message_bytes_, context_.spec.payload_bytes));
    command.message.resize(static_cast<std::size_t>(limit), 0);
    command.broadcast = !command.message.empty();
  }
  ++steps_taken_;
  return command;
}

void RandomWalkController::telemetry_into(Telemetry& t) const {
  t.state = 0;
  t.has_odometry = true;
  t.odometry_pose = Pose{x_m_, y_m_, heading_rad_};
  t.numbers.clear();
  t.lists.clear();
}

void RandomWalkController::reset() {
  rng_ = Rng(stream_seed(context_.run_seed, context_.robot_id, RandomPurpose::kController));
  walk_.reset();
  heading_rad_ = 0.0;
  x_m_ = y_m_ = 0.0;
  steps_taken_ = 0;
}

}  // namespace swarm
