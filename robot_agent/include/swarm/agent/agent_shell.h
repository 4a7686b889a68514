#pragma once
// The DDS side of one robot in a distributed run, shared by robot_agent (the controller in
// this process) and robot_gateway (the controller in a firmware, over a link): the run
// configuration, the join, frames in and commands out, the world's liveness, rejoining.
// What answers the frames is a RobotDriver.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <map>
#include <string>

#include "swarm/control/controller.h"
#include "swarm/idl/participant.h"
#include "swarm/robot/exit_codes.h"
#include "swarm/scenario/scenario.h"

namespace swarm {

/// Exit code of an agent or gateway whose join (or firmware) was refused
/// (swarm/robot/exit_codes.h).
inline constexpr int kExitAgentRefused = kExitRefused;

/// The shell's side, for a driver that answers from threads of its own (a gateway's link).
class AgentLink {
 public:
  virtual ~AgentLink() = default;
  /// The controller started by RobotDriver::start() runs now: the join is confirmed.
  virtual void started() = 0;
  /// The command (and telemetry) answering the frame of `command.tick`.
  virtual void answer(const ActuatorCommand& command, const Telemetry& telemetry) = 0;
  /// The controller went away (a firmware stopped): no join until the driver can_join() again,
  /// and then a fresh controller.
  virtual void controller_gone(const std::string& why) = 0;
  /// Ends the shell with `exit_code`, logging `reason`.
  virtual void fail(int exit_code, const std::string& reason) = 0;
  /// Bad input dropped on the driver's side, by reason: reported to the world, which adds it
  /// to summary.json's `rejected_samples`.
  virtual void report_rejections(const std::map<std::string, std::uint64_t>& counts) = 0;
};

/// What answers robot K's frames.
class RobotDriver {
 public:
  virtual ~RobotDriver() = default;
  /// Called once, before any other call, with the shell's side.
  virtual void attach(AgentLink& link) { (void)link; }
  /// The run's resolved scenario arrived: empty if this driver can drive robot `id` in it, else
  /// why not (the shell exits refused).
  virtual std::string accept(const Scenario& scenario, RobotId id) = 0;
  /// A join may be asked for now (a gateway: its firmware said hello and matches).
  virtual bool can_join() { return true; }
  /// A join was accepted: start a fresh controller for `context`. True when it runs now; false
  /// when the driver calls AgentLink::started() later.
  virtual bool start(const ControllerContext& context, const Scenario& scenario) = 0;
  /// The frame of a tick: true with the command and telemetry filled in now, or false when the
  /// driver answers later through AgentLink::answer().
  virtual bool step(const SensorFrame& frame, ActuatorCommand& command, Telemetry& telemetry) = 0;
  /// The run is over (finished, or the shell exits).
  virtual void finished(bool run_complete) { (void)run_complete; }
  /// The driver calls AgentLink::report_rejections() (the shell then publishes them).
  virtual bool reports_rejections() const { return false; }
  /// What drives the robot, for logs ("robot_agent", "robot_gateway").
  virtual std::string name() const = 0;
};

/// The options robot_agent and robot_gateway share.
struct AgentShellOptions {
  RobotId id = 0;                   ///< the robot to drive
  idl::DdsOptions dds;              ///< domain, world address, lease
  std::string log_file;             ///< log file (empty: stderr)
  double rejoin_s = 3.0;            ///< join again once the world went on this long without us, s
  double give_up_s = 0;             ///< exit after this long without a world, s
  std::int64_t nan_tick = -1;       ///< fault injection: the tick whose command carries NaN
};

/// Adds the shared options (--id, --domain, --discovery, --lease, --rejoin-after, --log,
/// --give-up-after, --fault-nan-at-tick) to `app`.
void add_agent_shell_options(CLI::App& app, AgentShellOptions& options);

/// Sets up logging and scheduling, then drives robot `options.id` with `driver` until the run
/// ends (0), a refusal (3), no world (idl::kExitGaveUp) or a signal (130).
int run_agent_shell(const AgentShellOptions& options, RobotDriver& driver, const std::string& process_name);

}  // namespace swarm
