#pragma once
// The robot firmware: the controller library over a hardware layer (docs/firmware.md). The
// layer has two backends behind one interface (Body): the link (a running simulation, over
// the wire protocol) and the hardware (the robot's own devices). No DDS, no Box2D, no YAML.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "swarm/firmware/wire.h"
#include "swarm/robot/robot_spec.h"
#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"

namespace swarm::firmware {

/// Exit codes of robot_firmware.
constexpr int kExitFinished = 0;  ///< the run finished
constexpr int kExitError = 1;     ///< bad options, a backend that cannot start
constexpr int kExitRefused = 3;   ///< the configuration does not match (either side said why)
constexpr int kExitLinkLost = 4;  ///< no gateway heard for --give-up-after

/// What the firmware is, as its hello says (empty or 0: whatever the run uses).
struct Identity {
  std::uint32_t robot_id = wire::kAnyRobot;  ///< the robot it is, or any
  std::string robot_kind;                    ///< "marxbot", "epuck", or empty
  std::string controller;                    ///< the controller it must run, or empty
  std::uint64_t params_hash = 0;             ///< wire::params_hash of its parameters, or 0
};

/// Something that happened to the body.
struct BodyEvent {
  enum class Kind {
    kNone,        ///< nothing within the wait
    kConfigured,  ///< a configuration to start a fresh controller with (`config`)
    kFrame,       ///< a sensor frame (`frame`)
    kFinished,    ///< the run is over
    kRefused,     ///< the other side refused this firmware (`reason`)
    kLost,        ///< the body is gone for good (`reason`)
  };
  Kind kind = Kind::kNone;  ///< what
  wire::Config config;      ///< kConfigured
  SensorFrame frame;        ///< kFrame
  std::string reason;       ///< kRefused, kLost
};

/// The hardware layer: a robot's body as its firmware sees it.
class Body {
 public:
  virtual ~Body() = default;
  /// Waits at most `timeout_ms` for the next event.
  virtual BodyEvent wait(int timeout_ms) = 0;
  /// The controller runs the configuration last received (`params_hash` of its parameters).
  virtual void running(std::uint64_t params_hash) = 0;
  /// Drives the actuators with `command`; `telemetry` goes where measurements go (the link).
  virtual void actuate(const ActuatorCommand& command, const Telemetry& telemetry) = 0;
  /// The firmware refuses the configuration, saying why.
  virtual void refuse(const std::string& why) = 0;
};

/// Empty when `config` suits a firmware that is `who` (its controller is built in, kind,
/// controller, parameters and robot id match), else why not.
std::string config_problem(const wire::Config& config, const Identity& who);

/// The firmware loop on `body` until the run ends, a refusal or `stop`; the exit code. In
/// lockstep the controller steps on every frame; in realtime on its own wall clock (the
/// configuration's period), on the latest frame, once per frame.
int run_firmware(Body& body, const Identity& who, const std::atomic<bool>& stop);

/// The link backend: the firmware's side of `uri` (`serial:PATH` or `udp:HOST:PORT`). Says
/// hello until configured, keeps the link alive, reopens it when it breaks; lost after
/// `give_up_s` without hearing a gateway. Throws std::runtime_error for a bad URI.
std::unique_ptr<Body> make_link_body(const std::string& uri, const Identity& who, double give_up_s);

/// One device of a robot and what it is used for.
struct DeviceBinding {
  std::string device;  ///< the device, as the robot's documentation names it
  std::string path;    ///< where the robot's Linux exposes it
  std::string role;    ///< the SensorFrame field it fills or the actuator it drives
};
/// The devices of `kind` the hardware backend reads and drives (docs/firmware.md).
std::vector<DeviceBinding> hardware_devices(RobotKind kind);
/// The hardware backend for `kind`. Throws std::runtime_error naming what is missing on a
/// machine without the robot's devices, and, where they are present, that their drivers are
/// not written yet: it never makes readings up.
std::unique_ptr<Body> make_hardware_body(RobotKind kind);

/// Fault injection (tests): at the command of `tick`, also send one message of each kind of
/// bad input (bad CRC, truncated, oversized, wrong version, out of order, garbage) before it.
struct FaultInjection {
  std::int64_t corrupt_at_tick = -1;  ///< -1: none
};
/// The link backend, with faults injected.
std::unique_ptr<Body> make_link_body(const std::string& uri, const Identity& who, double give_up_s,
                                     const FaultInjection& faults);

}  // namespace swarm::firmware
