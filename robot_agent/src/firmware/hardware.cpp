// The hardware backend of the firmware's hardware layer: which device of a marXbot or an
// e-puck fills which SensorFrame field and which actuator each command field drives
// (docs/firmware.md). A skeleton: it checks that the robot's devices are there and refuses to
// start otherwise, and, since their drivers are not written yet, refuses on a robot too. It
// never makes a reading up.

#include <filesystem>
#include <set>
#include <stdexcept>

#include "swarm/firmware/firmware.h"

namespace swarm::firmware {

std::vector<DeviceBinding> hardware_devices(RobotKind kind) {
  switch (kind) {
    case RobotKind::kMarxbot:
      // The marXbot's Linux board (ARM) reaches its modules' microcontrollers over a CAN bus.
      return {
          {"CAN bus to the module microcontrollers", "/sys/class/net/can0",
           "every module below: base, range-and-bearing, gripper"},
          {"base: 24 infrared proximity sensors", "can0",
           "SensorFrame::proximity (sensor i at 2*pi*i/24, distance from the body surface)"},
          {"base: ground sensors", "can0", "SensorFrame::ground (white floor, grey source, black nest)"},
          {"base: treels (wheel motors with encoders)", "can0",
           "ActuatorCommand::left_mps/right_mps in; SensorFrame::odometry_left_m/right_m from the "
           "encoders of the previous tick"},
          {"range-and-bearing module", "can0",
           "SensorFrame::neighbours and ::messages in; ActuatorCommand::broadcast/message out "
           "(payload <= payload_bytes)"},
          {"gripper module", "can0",
           "ActuatorCommand::gripper (grab, drop); SensorFrame::gripper_holding"},
          {"omnidirectional camera", "/dev/video0", "SensorFrame::blobs (range, bearing of items)"},
      };
    case RobotKind::kEpuck:
      // An e-puck with a Linux extension board (ARM) reaches its microcontroller over I2C.
      return {
          {"I2C bus to the e-puck's microcontroller and extension turrets", "/dev/i2c-12",
           "every device below"},
          {"8 infrared proximity sensors", "/dev/i2c-12",
           "SensorFrame::proximity (sensor i at 2*pi*i/8, distance from the body surface)"},
          {"ground sensor module", "/dev/i2c-12", "SensorFrame::ground"},
          {"stepper motors (left, right)", "/dev/i2c-12",
           "ActuatorCommand::left_mps/right_mps in; SensorFrame::odometry_left_m/right_m from the "
           "steps made in the previous tick"},
          {"range-and-bearing turret", "/dev/i2c-12",
           "SensorFrame::neighbours and ::messages in; ActuatorCommand::broadcast/message out"},
          {"(no gripper, no omnidirectional camera)", "",
           "SensorFrame::blobs stays empty, gripper_holding false; a gripper command is ignored"},
      };
  }
  return {};
}

std::unique_ptr<Body> make_hardware_body(RobotKind kind) {
  std::string missing;
  std::set<std::string> checked;
  for (const DeviceBinding& d : hardware_devices(kind)) {
    if (d.path.empty() || d.path[0] != '/') continue;  // reached through another device
    if (!checked.insert(d.path).second) continue;
    if (!std::filesystem::exists(d.path)) missing += "\n  " + d.path + " (" + d.device + ")";
  }
  if (!missing.empty()) {
    throw std::runtime_error("--hardware " + to_string(kind) + ": this machine is not a robot of kind " +
                             to_string(kind) + ": missing" + missing +
                             "\n(use --link to run against a simulation; see docs/firmware.md)");
  }
  throw std::runtime_error("--hardware " + to_string(kind) + ": the devices are present, but their "
                           "drivers are not written yet (docs/firmware.md lists which device fills "
                           "which field); refusing to start rather than making readings up");
}

}  // namespace swarm::firmware
