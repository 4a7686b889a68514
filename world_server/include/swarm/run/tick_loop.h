#pragma once
// The one tick loop of every run (design: the tick): sense -> control hand-off -> route beside
// the physics step -> apply and step -> record. `swarm run` drives it with the controllers in
// this process; the world server with agents and a comm bridge in other processes. Only the
// TickDriver differs: every line that decides what the world does is here or in the cores.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/run/run_recorder.h"
#include "swarm/scenario/scenario.h"
#include "swarm/physics/world.h"

namespace swarm {

class TickLoop;

/// Who controls the robots and routes their messages: in process, or other processes.
class TickDriver {
 public:
  virtual ~TickDriver() = default;
  /// Tick t's control: each controlled robot r gets its frame (loop.sense(r, frame)) and
  /// `commands[r]` is set to its command (nullptr: none, the robot stops).
  virtual void control(Tick t, TickLoop& loop, std::vector<const ActuatorCommand*>& commands) = 0;
  /// Every robot's telemetry after the last control step, by id.
  virtual const std::vector<Telemetry>& telemetry() const = 0;
  /// Starts routing tick t's broadcasts on the true poses of t (runs beside the physics step).
  virtual void route(Tick t, std::vector<CommRobot> senders,
                     const std::vector<WallSegment>& walls) = 0;
  /// After the physics step: tick t's deliveries into `out`; false when none came.
  virtual bool deliveries(Tick t, Deliveries& out) = 0;
  /// Tick t is done and recorded (the world is at t + 1).
  virtual void after_tick(Tick /*t*/) {}
  /// True to end the run before its last tick (e.g. on a signal).
  virtual bool stop() const { return false; }
};

/// The world, the recorder and the deliveries in flight of one run.
class TickLoop {
 public:
  /// A run of `scenario` writing `out_dir` (empty: nothing), recording what `record` says.
  TickLoop(const Scenario& scenario, const std::string& out_dir, RecordOptions record);

  /// The world (read-only).
  const World& world() const { return world_; }
  /// Robot r's frame of the current tick: what the world senses, the messages delivered to it
  /// during the previous tick (moved out), and the oracle pose when the controller needs it.
  /// Thread-safe for different robots during TickDriver::control().
  void sense(RobotId r, SensorFrame& frame);
  /// Runs the scenario's ticks (from tick 0, after recording it) until the end, driver.stop()
  /// or a measure's done(). Throws std::runtime_error when physics gives a robot a non-finite pose (a
  /// run never records NaN).
  void run(TickDriver& driver);
  /// Writes summary.json and closes the run directory; summary.json's content.
  nlohmann::json finish(double wall_time_s, const std::vector<Telemetry>& telemetry,
                        RunFaults faults, const nlohmann::json& extra);
  /// Ticks the driver delivered no messages for.
  std::uint64_t ticks_without_deliveries() const { return ticks_without_deliveries_; }

 private:
  void check_finite(Tick t) const;
  const Scenario& scenario_;
  World world_;
  RunRecorder recorder_;
  bool oracle_ = false;
  Deliveries deliveries_;  // routed during tick t-1, folded into the frames of tick t
  Deliveries next_;
  std::vector<const ActuatorCommand*> commands_;
  std::uint64_t ticks_without_deliveries_ = 0;
};

}  // namespace swarm
