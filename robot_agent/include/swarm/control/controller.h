#pragma once
// Controller interface: a robot's brain, stepped once per tick with the robot's sensor frame.

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/robot/robot_spec.h"
#include "swarm/robot/types.h"

namespace swarm {

/// What a controller is told when it starts.
struct ControllerContext {
  RobotId robot_id = 0;          ///< this robot's id
  RobotSpec spec;                ///< this robot's body and sensors
  std::uint64_t run_seed = 0;    ///< the run's seed; draw streams with stream_seed()
  double dt_s = 0.1;             ///< control period, seconds
  nlohmann::json params = nlohmann::json::object();  ///< `controller.params` of the scenario
  Vec2 true_nest{0.0, 0.0};        ///< oracle: nest centre, world frame (perfect information only)
  std::vector<Vec2> true_sources;  ///< oracle: source centres, world frame, scenario order
};

/// A robot controller. One instance per robot; never shared between threads.
class Controller {
 public:
  virtual ~Controller() = default;
  /// Every parameter this controller reads from `controller.params`, with its default value.
  /// The scenario loader rejects other keys and values of another JSON type.
  virtual nlohmann::json default_params() const = 0;
  /// Starts (or restarts) the controller for a robot; called before the first step.
  /// `context.params` holds every key of default_params(), merged with the scenario's values.
  virtual void init(const ControllerContext& context) = 0;
  /// One control step: sensor frame of tick t in, actuator command of tick t out.
  virtual ActuatorCommand step(const SensorFrame& frame) = 0;
  /// Forgets all state, as after init() with the same context.
  virtual void reset() = 0;
  /// State and beliefs after the last step (for recordings and metrics; never sent to robots),
  /// written into `out` so its buffers can be reused tick after tick.
  virtual void telemetry_into(Telemetry& out) const { out = Telemetry{}; }
  /// The same as a value.
  Telemetry telemetry() const {
    Telemetry t;
    telemetry_into(t);
    return t;
  }
  /// True when the controller needs the oracle fields of its frames (perfect information).
  virtual bool needs_true_pose() const { return false; }
};

/// Factory for a controller by scenario name; nullptr when the name is unknown.
std::unique_ptr<Controller> make_controller(const std::string& name);
/// Names of every registered controller, sorted.
std::vector<std::string> controller_names();

}  // namespace swarm
