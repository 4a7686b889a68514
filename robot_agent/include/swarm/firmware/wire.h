#pragma once
// The wire protocol between a robot's firmware and its gateway (docs/firmware.md, byte by
// byte): framed, versioned, sequenced, CRC-32-checked messages over a serial line or UDP.
// Frames and commands carry the same fields as the DDS SensorFrame and ActuatorCommand, with
// the same bounds: every payload is the fields of its struct's list (swarm/robot/fields.h) in
// list order, the lists of the frame and the command beside those structs, the others below.
// Plain C++ (no DDS): the firmware build links it.

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "swarm/robot/robot_spec.h"
#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"

namespace swarm::wire {

/// First two bytes of every message (resynchronisation mark on a byte stream).
constexpr std::uint8_t kMagic0 = 0xA5;
/// Second byte of the mark.
constexpr std::uint8_t kMagic1 = 0x5A;
/// Protocol version of this build; a message of another version is rejected. 2: the hello's
/// link nonce, hellos both ways.
constexpr std::uint8_t kVersion = 2;
/// Bytes before the payload: mark, version, type, payload length, sequence, tick.
constexpr std::size_t kHeaderBytes = 24;
/// Bytes after the payload: CRC-32 of header and payload.
constexpr std::size_t kCrcBytes = 4;
/// Largest payload accepted (a frame at every DDS bound is about 36 KiB).
constexpr std::size_t kMaxPayloadBytes = 48 * 1024;
/// Largest message on the wire.
constexpr std::size_t kMaxMessageBytes = kHeaderBytes + kMaxPayloadBytes + kCrcBytes;

/// Bounds of the variable parts; a frame's and a command's are the robot interface's
/// (kMaxProximity, kMaxNeighbours, kMaxMessages, kMaxBlobs, kMaxPayload in swarm/robot/types.h).
constexpr std::size_t kMaxKindChars = 32;        ///< robot kind name
constexpr std::size_t kMaxControllerChars = 64;  ///< controller name
constexpr std::size_t kMaxParamsChars = 16 * 1024;  ///< controller parameters, JSON text
constexpr std::size_t kMaxSources = 64;          ///< oracle source centres
constexpr std::size_t kMaxReasonChars = 256;     ///< a bye's reason

/// Robot id of a hello from a firmware that serves whichever robot its gateway drives.
constexpr std::uint32_t kAnyRobot = 0xFFFFFFFFu;

/// What a message is; the byte in the header.
enum class MessageType : std::uint8_t {
  kHello = 1,    ///< firmware -> gateway: who the firmware is (repeated until configured);
                 ///< gateway -> firmware: the answer, with the gateway's link nonce
  kConfig = 2,   ///< gateway -> firmware: the run's configuration; (re)starts the controller
  kReady = 3,    ///< firmware -> gateway: configured (and every second as a keep-alive)
  kFrame = 4,    ///< gateway -> firmware: the sensor frame of a tick
  kCommand = 5,  ///< firmware -> gateway: the actuator command and telemetry of a tick
  kBye = 6,      ///< either way: the link ends (run finished, configuration refused, shutdown)
};

/// Firmware -> gateway: who the firmware is. Empty strings and 0 mean "whatever the run uses".
/// Gateway -> firmware, the answer to a hello (link_session.h): the robot, kind, controller and
/// parameters hash it serves, the firmware session answered and the gateway's link nonce.
struct Hello {
  std::uint32_t robot_id = kAnyRobot;  ///< the robot it is, or kAnyRobot
  std::string robot_kind;              ///< "marxbot", "epuck", or empty
  std::string controller;              ///< controller it must run, or empty
  std::uint64_t params_hash = 0;       ///< params_hash() of the parameters it expects, or 0
  std::uint64_t firmware_session = 0;  ///< random per firmware start (an answer: the one answered)
  /// The gateway's link nonce (random per gateway start): in a firmware's hello the one its
  /// gateway gave it, 0 before any answer; in the gateway's answer its own.
  std::uint64_t link_nonce = 0;
};
/// Hello's fields, in wire order (swarm/robot/fields.h): a new field of Hello is its member
/// above and one line here.
#define SWARM_WIRE_HELLO_FIELDS(FIELD, BOUNDED) \
  FIELD(robot_id)                               \
  BOUNDED(robot_kind, kMaxKindChars)            \
  BOUNDED(controller, kMaxControllerChars)      \
  FIELD(params_hash)                            \
  FIELD(firmware_session)                       \
  FIELD(link_nonce)
SWARM_CHECK_FIELD_LIST(Hello, SWARM_WIRE_HELLO_FIELDS);

/// Gateway -> firmware: everything the controller is started with (no scenario file needed).
struct Config {
  std::uint64_t firmware_session = 0;  ///< the hello this answers
  std::uint32_t robot_id = 0;          ///< robot id in the run
  std::string controller;              ///< registry name
  std::string params_json;             ///< every parameter, defaults merged (JSON object)
  std::uint64_t params_hash = 0;       ///< params_hash() of params_json
  std::uint64_t run_seed = 0;          ///< the run's seed
  double dt_s = 0.1;                   ///< control period, s
  bool realtime = false;               ///< clock.mode realtime (else lockstep)
  double clock_speed = 1.0;            ///< realtime speed factor
  RobotSpec spec;                      ///< body and sensors (spec.kind is the robot kind)
  Vec2 true_nest{0.0, 0.0};            ///< oracle: nest centre, world frame, m
  std::vector<Vec2> true_sources;      ///< oracle: source centres, world frame, m
};
/// Config's fields, in wire order (a Vec2 travels as x, y).
#define SWARM_WIRE_CONFIG_FIELDS(FIELD, BOUNDED) \
  FIELD(firmware_session)                        \
  FIELD(robot_id)                                \
  BOUNDED(controller, kMaxControllerChars)       \
  BOUNDED(params_json, kMaxParamsChars)          \
  FIELD(params_hash)                             \
  FIELD(run_seed)                                \
  FIELD(dt_s)                                    \
  FIELD(realtime)                                \
  FIELD(clock_speed)                             \
  FIELD(spec)                                    \
  FIELD(true_nest)                               \
  BOUNDED(true_sources, kMaxSources)
SWARM_CHECK_FIELD_LIST(Config, SWARM_WIRE_CONFIG_FIELDS);

/// Firmware -> gateway: the configuration of `firmware_session` runs.
struct Ready {
  std::uint64_t firmware_session = 0;  ///< this firmware's session
  std::uint64_t params_hash = 0;       ///< hash of the parameters it runs with
};
/// Ready's fields, in wire order.
#define SWARM_WIRE_READY_FIELDS(FIELD, BOUNDED) \
  FIELD(firmware_session)                       \
  FIELD(params_hash)
SWARM_CHECK_FIELD_LIST(Ready, SWARM_WIRE_READY_FIELDS);

/// Firmware -> gateway: a command with the controller's telemetry after that step.
struct Command {
  ActuatorCommand command;  ///< robot id, tick, wheels, gripper, message
  Telemetry telemetry;      ///< shaped by the controller's declaration
};
/// Command's fields, in wire order: the command's list, then the telemetry's.
#define SWARM_WIRE_COMMAND_FIELDS(FIELD, BOUNDED) \
  FIELD(command)                                  \
  FIELD(telemetry)
SWARM_CHECK_FIELD_LIST(Command, SWARM_WIRE_COMMAND_FIELDS);

/// Why a link ends.
enum class ByeReason : std::uint8_t {
  kFinished = 0,  ///< the run is over
  kRefused = 1,   ///< the hello or configuration does not match (reason says how)
  kShutdown = 2,  ///< the sender stops (signal, error)
};

/// Either way: the link ends, with why.
struct Bye {
  ByeReason code = ByeReason::kShutdown;  ///< why
  std::string reason;                     ///< human-readable; cut to kMaxReasonChars on the wire
};
/// Bye's fields, in wire order.
#define SWARM_WIRE_BYE_FIELDS(FIELD, BOUNDED) \
  BOUNDED(code, ByeReason::kShutdown)         \
  BOUNDED(reason, kMaxReasonChars)
SWARM_CHECK_FIELD_LIST(Bye, SWARM_WIRE_BYE_FIELDS);

/// One message: header fields and body.
struct Message {
  std::uint64_t sequence = 0;  ///< per-sender counter, strictly increasing within a link session
  std::uint64_t tick = 0;      ///< the tick of a frame or command; 0 otherwise
  std::variant<Hello, Config, Ready, SensorFrame, Command, Bye> body;  ///< by MessageType
  /// The header's type byte of body.
  MessageType type() const;
};

/// Why a received message was dropped; the names are `rejected_samples` keys.
enum class Rejection {
  kGarbage,       ///< "wire_garbage": bytes before a message mark, skipped
  kWrongVersion,  ///< "wire_wrong_version": a message of another protocol version
  kOversized,     ///< "wire_oversized": declared payload longer than kMaxPayloadBytes
  kTruncated,     ///< "wire_truncated": a message cut short (another began inside it)
  kBadCrc,        ///< "wire_bad_crc": checksum mismatch
  kOutOfOrder,    ///< "wire_out_of_order": sequence not above the last one taken
  kBadPayload,    ///< "wire_bad_payload": checksum right, payload not a valid message body
  kUnknownType,   ///< "wire_unknown_type": a type byte this version does not know
};
/// The `rejected_samples` key of `reason`.
const char* to_string(Rejection reason);
/// Dropped messages by reason key.
using RejectionCounts = std::map<std::string, std::uint64_t>;

/// 64-bit FNV-1a of the parameters' canonical JSON text (keys sorted): what hellos compare.
std::uint64_t params_hash(const nlohmann::json& params);
/// CRC-32 (IEEE 802.3, as zlib's crc32) of `size` bytes.
std::uint32_t crc32(const std::uint8_t* data, std::size_t size);

/// The bytes of `message` on the wire. Throws std::length_error when a part exceeds its bound.
std::vector<std::uint8_t> encode(const Message& message);

/// Reads messages off a byte stream (a serial line): resynchronises on the mark after bad
/// bytes, drops and counts what is not a valid, in-order message of this version.
class StreamDecoder {
 public:
  /// Appends received bytes.
  void feed(const std::uint8_t* data, std::size_t size);
  /// The next valid message, or nothing until more bytes come.
  std::optional<Message> next();
  /// The stream ended or was reopened: a message begun and not finished is counted truncated,
  /// and the sequence starts over.
  void reset();
  /// Messages dropped so far, by reason.
  const RejectionCounts& rejected() const { return rejected_; }
  /// Bytes held, waiting for the rest of a message.
  std::size_t pending_bytes() const { return buffer_.size() - start_; }

 private:
  void reject(Rejection reason);
  void drop(std::size_t bytes);
  std::vector<std::uint8_t> buffer_;
  std::size_t start_ = 0;
  bool resyncing_ = false;  // bytes skipped after a counted rejection are not counted again
  std::optional<std::uint64_t> last_sequence_;
  RejectionCounts rejected_;
};

/// Decodes one datagram (UDP): exactly one message. Counts a rejection into `rejected`.
/// `last_sequence` is the sender's last sequence taken (updated when this one is taken).
std::optional<Message> decode_datagram(const std::uint8_t* data, std::size_t size,
                                       std::optional<std::uint64_t>& last_sequence,
                                       RejectionCounts& rejected);

}  // namespace swarm::wire
