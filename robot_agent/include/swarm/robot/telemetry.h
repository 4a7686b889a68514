#pragma once
// Telemetry: what a controller reports about itself each tick, for measurement only (no robot
// ever reads another's). Its shape is declared once by the controller (TelemetrySpec) and
// travels as is in process and over DDS (bounded sequences of the same sizes as below).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "swarm/robot/types.h"

namespace swarm {

/// Most states a controller may declare (telemetry carries the index).
constexpr std::size_t kMaxTelemetryStates = 64;
/// Most named numbers in a telemetry declaration.
constexpr std::size_t kMaxTelemetryNumbers = 32;
/// Most named integer lists in a telemetry declaration.
constexpr std::size_t kMaxTelemetryLists = 8;
/// Most elements of one integer list.
constexpr std::size_t kMaxTelemetryListLength = 64;

/// One named value a controller reports: a number, or a short list of small integers.
struct TelemetryValueSpec {
  std::string name;      ///< column-safe name, e.g. "source_confidence"
  double min = 0.0;      ///< smallest allowed value (of the number, or of each list element)
  double max = 0.0;      ///< largest allowed value
  std::size_t max_length = 0;  ///< lists: most elements (<= kMaxTelemetryListLength)
  std::string unit;      ///< e.g. "m", "1/m", "" for counts
  std::string meaning;   ///< one line
};

/// A controller's telemetry declaration: its states, its numbers and its lists, in order.
struct TelemetrySpec {
  std::vector<std::string> states{"default"};  ///< Telemetry::state indexes this list
  bool odometry = false;                        ///< Telemetry::odometry_pose is reported
  std::vector<TelemetryValueSpec> numbers;      ///< Telemetry::numbers, in this order
  std::vector<TelemetryValueSpec> lists;        ///< Telemetry::lists, in this order

  /// Index of the number called `name`, or -1.
  int number_index(const std::string& name) const;
  /// Index of the list called `name`, or -1.
  int list_index(const std::string& name) const;
  /// Empty when the declaration fits the bounds above (names unique, non-empty, min <= max),
  /// else what is wrong.
  std::string problem() const;
};

/// What a controller reports after a step, shaped by its TelemetrySpec.
struct Telemetry {
  std::uint16_t state = 0;     ///< index into TelemetrySpec::states
  bool has_odometry = false;   ///< odometry_pose is filled
  Pose odometry_pose;          ///< the robot's own pose estimate, odometric frame
  std::vector<double> numbers;                   ///< one per declared number
  std::vector<std::vector<std::int32_t>> lists;  ///< one per declared list

  /// A telemetry of `spec`'s shape: state 0, numbers 0, lists empty.
  static Telemetry shaped(const TelemetrySpec& spec);
};
/// Telemetry's fields, in the order the wire carries them (swarm/robot/fields.h).
#define SWARM_TELEMETRY_FIELDS(FIELD, BOUNDED)  \
  FIELD(state)                                  \
  FIELD(has_odometry)                           \
  FIELD(odometry_pose)                          \
  BOUNDED(numbers, kMaxTelemetryNumbers)        \
  BOUNDED(lists, kMaxTelemetryLists, kMaxTelemetryListLength)
SWARM_CHECK_FIELD_LIST(Telemetry, SWARM_TELEMETRY_FIELDS);

/// Name of the state `telemetry` is in ("?" when its index is out of range).
const std::string& state_of(const TelemetrySpec& spec, const Telemetry& telemetry);

/// Empty when `telemetry` fits `spec` (state index, counts, list lengths, bounds, finite
/// numbers), else what is wrong; for telemetry that came from another process.
std::string telemetry_problem(const Telemetry& telemetry, const TelemetrySpec& spec);

}  // namespace swarm
