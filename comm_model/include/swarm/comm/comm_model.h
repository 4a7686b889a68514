#pragma once
// The pure message-routing model: who hears which broadcast in one tick, with what range and
// bearing. A function of plain data, seeded, independent of the order of its inputs.

#include <cstdint>
#include <string>
#include <vector>

#include "swarm/robot/types.h"

namespace swarm {

/// How simultaneous messages at one receiver interfere.
enum class CollisionModel {
  kNone,           ///< every message in range gets through
  kCapacity,       ///< a receiver takes at most `capacity` messages per tick, the rest lost at random
  kProbabilistic,  ///< each of n senders in range of a receiver gets through with probability 1/n
};

/// Parses "none" / "capacity" / "probabilistic"; throws std::invalid_argument otherwise.
CollisionModel collision_model_from_string(const std::string& name);
/// Scenario name of a collision model.
std::string to_string(CollisionModel model);

/// Comm model parameters (the scenario's `comm` section).
struct CommParams {
  bool enabled = true;                 ///< false: nothing is delivered
  bool occlusion = true;               ///< walls and other robot bodies block line of sight
  double range_noise_sigma_m = 0.0;    ///< Gaussian noise on the delivered range, m
  double bearing_noise_sigma_rad = 0.0;  ///< Gaussian noise on the delivered bearing, rad
  double drop_probability = 0.0;       ///< each delivery independently lost with this probability
  CollisionModel collisions = CollisionModel::kNone;  ///< interference model
  int capacity = 4;                    ///< messages per receiver per tick, for kCapacity
};

/// One robot as the comm model sees it: pose, body, message range and what it sends.
struct CommRobot {
  RobotId id = 0;                       ///< robot id
  Pose pose;                            ///< true pose at the tick, world frame
  double radius_m = 0.085;              ///< body radius (occluder), m
  double message_range_m = 0.7;         ///< messaging range of this robot's kind, m
  int payload_bytes = 10;               ///< payload limit of this robot's kind, bytes
  bool sends = false;                   ///< broadcasts this tick
  std::vector<std::uint8_t> message;    ///< payload (only when sends)
};

/// A wall segment that blocks line of sight, world frame, metres.
struct WallSegment {
  Vec2 a;  ///< first end, m
  Vec2 b;  ///< second end, m
};

/// Per-tick accounting of the comm model.
struct CommStats {
  std::uint64_t sent = 0;               ///< broadcasts accepted for routing
  std::uint64_t rejected_oversize = 0;  ///< broadcasts refused: payload over the sender's limit
  std::uint64_t delivered = 0;          ///< deliveries made
  std::uint64_t occluded = 0;           ///< sender-receiver pairs in range but blocked
  std::uint64_t collided = 0;           ///< deliveries lost to the collision model
  std::uint64_t dropped = 0;            ///< deliveries lost to drop_probability
};
/// CommStats' fields, for the DDS conversion (swarm/robot/fields.h).
#define SWARM_COMM_STATS_FIELDS(FIELD, BOUNDED) \
  FIELD(sent)                                   \
  FIELD(rejected_oversize)                      \
  FIELD(delivered)                              \
  FIELD(occluded)                               \
  FIELD(collided)                               \
  FIELD(dropped)
SWARM_CHECK_FIELD_LIST(CommStats, SWARM_COMM_STATS_FIELDS);

/// Deliveries of one tick: `inbox[k]` holds what robots[k] receives, sorted by sender id.
struct Deliveries {
  std::vector<std::vector<ReceivedMessage>> inbox;  ///< one entry per input robot, input order
  CommStats stats;                                  ///< what happened this tick
};

/// Routes one tick of broadcasts. Every robot is both a potential sender and a receiver.
/// Receivers get a message from each sender within the *sender's* message range, in line of
/// sight (if occlusion is on), surviving drops and collisions. Random draws come from streams
/// seeded by (run_seed, receiver id, kComm, tick), so the result does not depend on the order of
/// `robots`. Range and bearing are measured in the receiver's frame.
Deliveries route_messages(const CommParams& params, const std::vector<CommRobot>& robots,
                          const std::vector<WallSegment>& walls, std::uint64_t run_seed, Tick tick);

}  // namespace swarm
