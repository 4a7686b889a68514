#pragma once
// Plain data exchanged between a robot's body (simulated or real) and its controller.
// No DDS, no Box2D: this header is shared by the simulator, the agent and the firmware build.
// Each struct's fields are listed once after it (swarm/robot/fields.h says how the lists read);
// the DDS conversion, the firmware wire codec and copy_all_but_messages() derive from them.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "swarm/robot/fields.h"

namespace swarm {

using Vec2 = Eigen::Vector2d;  ///< 2-D vector in metres (or unitless for directions).

/// Simulation tick index; tick t covers [t*dt, (t+1)*dt).
using Tick = std::uint64_t;
/// Robot identifier, unique within a run, 0..N-1 in scenario order.
using RobotId = std::uint32_t;

/// Pose in the world frame: position (m) and heading (rad, counter-clockwise from +x).
struct Pose {
  double x_m = 0.0;      ///< metres, world frame
  double y_m = 0.0;      ///< metres, world frame
  double theta_rad = 0;  ///< radians, counter-clockwise from world +x
};
/// Pose's fields, for the DDS conversion and the wire codec (swarm/robot/fields.h).
#define SWARM_POSE_FIELDS(FIELD, BOUNDED) \
  FIELD(x_m)                              \
  FIELD(y_m)                              \
  FIELD(theta_rad)
SWARM_CHECK_FIELD_LIST(Pose, SWARM_POSE_FIELDS);

/// Floor colour seen by the ground sensors: floor, source (grey) or nest (black).
enum class GroundColour : std::uint8_t { kWhite = 0, kGrey = 1, kBlack = 2 };

/// One short-range infrared proximity sensor; sensor i of n looks at angle 2*pi*i/n (robot frame).
struct ProximityReading {
  double angle_rad = 0.0;    ///< direction of the sensor in the robot frame, radians
  bool detected = false;     ///< something within the sensor's range
  double distance_m = 0.0;   ///< distance from the robot's body surface to the obstacle, if detected
};
/// ProximityReading's fields (swarm/robot/fields.h).
#define SWARM_PROXIMITY_READING_FIELDS(FIELD, BOUNDED) \
  FIELD(angle_rad)                                     \
  FIELD(detected)                                      \
  FIELD(distance_m)
SWARM_CHECK_FIELD_LIST(ProximityReading, SWARM_PROXIMITY_READING_FIELDS);

/// A neighbour seen by the range-and-bearing sensor (positions, used for avoidance).
struct NeighbourReading {
  RobotId id = 0;             ///< the neighbour's robot id
  double range_m = 0.0;       ///< centre-to-centre distance, metres
  double bearing_rad = 0.0;   ///< bearing in the receiver's frame, radians in [-pi, pi]
};
/// NeighbourReading's fields (swarm/robot/fields.h).
#define SWARM_NEIGHBOUR_READING_FIELDS(FIELD, BOUNDED) \
  FIELD(id)                                            \
  FIELD(range_m)                                       \
  FIELD(bearing_rad)
SWARM_CHECK_FIELD_LIST(NeighbourReading, SWARM_NEIGHBOUR_READING_FIELDS);

/// Most bytes of one range-and-bearing message (the DDS and wire bound; a kind's payload_bytes
/// is at most this).
constexpr std::size_t kMaxPayload = 64;

/// A message delivered by range-and-bearing communication during the previous tick.
struct ReceivedMessage {
  RobotId sender = 0;                  ///< id of the sending robot
  double range_m = 0.0;                ///< measured sender distance, metres (may carry noise)
  double bearing_rad = 0.0;            ///< measured sender bearing in the receiver frame, radians
  std::vector<std::uint8_t> payload;   ///< bytes sent, at most the sender kind's payload size
};
/// ReceivedMessage's fields (swarm/robot/fields.h).
#define SWARM_RECEIVED_MESSAGE_FIELDS(FIELD, BOUNDED) \
  FIELD(sender)                                       \
  FIELD(range_m)                                      \
  FIELD(bearing_rad)                                  \
  BOUNDED(payload, kMaxPayload)
SWARM_CHECK_FIELD_LIST(ReceivedMessage, SWARM_RECEIVED_MESSAGE_FIELDS);

/// An item seen by the omnidirectional camera.
struct CameraBlob {
  double range_m = 0.0;      ///< centre-to-centre distance to the item, metres
  double bearing_rad = 0.0;  ///< bearing in the robot frame, radians in [-pi, pi]
};
/// CameraBlob's fields (swarm/robot/fields.h).
#define SWARM_CAMERA_BLOB_FIELDS(FIELD, BOUNDED) \
  FIELD(range_m)                                 \
  FIELD(bearing_rad)
SWARM_CHECK_FIELD_LIST(CameraBlob, SWARM_CAMERA_BLOB_FIELDS);

/// Bounds of a sensor frame's sequences (the DDS types' and the wire's).
constexpr std::size_t kMaxProximity = 64;    ///< proximity readings per frame
constexpr std::size_t kMaxNeighbours = 256;  ///< range-and-bearing neighbours per frame
constexpr std::size_t kMaxMessages = 256;    ///< messages delivered per frame
constexpr std::size_t kMaxBlobs = 256;       ///< camera blobs per frame

/// Everything robot r senses at the start of tick t.
struct SensorFrame {
  RobotId robot_id = 0;                        ///< whose frame this is
  Tick tick = 0;                               ///< the tick this frame opens
  GroundColour ground = GroundColour::kWhite;  ///< colour under the robot's centre
  std::vector<ProximityReading> proximity;     ///< ring of short-range sensors, robot frame
  std::vector<NeighbourReading> neighbours;    ///< robots within range-and-bearing sensing range
  std::vector<ReceivedMessage> messages;       ///< messages delivered during tick t-1
  std::vector<CameraBlob> blobs;               ///< items within camera range (empty without camera)
  bool gripper_holding = false;                ///< the gripper holds an item
  double odometry_left_m = 0.0;   ///< distance the left wheel was commanded to travel in t-1, m
  double odometry_right_m = 0.0;  ///< distance the right wheel was commanded to travel in t-1, m
  bool has_true_pose = false;     ///< oracle: true_pose is filled (perfect-information control)
  Pose true_pose;                 ///< oracle: the robot's true pose, world frame
};
/// SensorFrame's fields, in the order the wire carries them (docs/firmware.md; the tick travels
/// in the wire's header). A sensor added to the struct is added here, the world senses it
/// (World::sense) and the IDL carries it (idl/swarm_types.idl); the rest follows from the list.
#define SWARM_SENSOR_FRAME_FIELDS(FIELD, BOUNDED) \
  FIELD(robot_id)                                 \
  FIELD(tick)                                     \
  BOUNDED(ground, GroundColour::kBlack)           \
  BOUNDED(proximity, kMaxProximity)               \
  BOUNDED(neighbours, kMaxNeighbours)             \
  BOUNDED(messages, kMaxMessages)                 \
  BOUNDED(blobs, kMaxBlobs)                       \
  FIELD(gripper_holding)                          \
  FIELD(odometry_left_m)                          \
  FIELD(odometry_right_m)                         \
  FIELD(has_true_pose)                            \
  FIELD(true_pose)
SWARM_CHECK_FIELD_LIST(SensorFrame, SWARM_SENSOR_FRAME_FIELDS);

/// Makes `to` the frame `from` without its messages (`to.messages` emptied, its capacity kept),
/// for a controller that hands on the frame with the messages it sorted itself. Every other
/// field of SWARM_SENSOR_FRAME_FIELDS is copied, a new one too.
void copy_all_but_messages(const SensorFrame& from, SensorFrame& to);

/// Gripper request for one tick.
enum class GripperAction : std::uint8_t { kNone = 0, kGrab = 1, kDrop = 2 };

/// What robot r's controller asks of its body for tick t.
struct ActuatorCommand {
  RobotId robot_id = 0;                    ///< whose command this is
  Tick tick = 0;                           ///< the tick this command answers
  double left_mps = 0.0;                   ///< commanded left wheel speed, m/s
  double right_mps = 0.0;                  ///< commanded right wheel speed, m/s
  GripperAction gripper = GripperAction::kNone;  ///< gripper request
  bool broadcast = false;                  ///< send `message` this tick
  std::vector<std::uint8_t> message;       ///< payload to broadcast, <= payload size
};
/// ActuatorCommand's fields, in the order the wire carries them (the tick in its header).
#define SWARM_ACTUATOR_COMMAND_FIELDS(FIELD, BOUNDED) \
  FIELD(robot_id)                                     \
  FIELD(tick)                                         \
  FIELD(left_mps)                                     \
  FIELD(right_mps)                                    \
  BOUNDED(gripper, GripperAction::kDrop)              \
  FIELD(broadcast)                                    \
  BOUNDED(message, kMaxPayload)
SWARM_CHECK_FIELD_LIST(ActuatorCommand, SWARM_ACTUATOR_COMMAND_FIELDS);

}  // namespace swarm
