#pragma once
// recording.mcap: a run's full recording (docs/recordings.md) in MCAP with JSON-schema channels,
// one message per channel and tick, all robots of the tick in arrays indexed by robot id:
//   /poses       true poses (x_m, y_m, theta_rad), every tick
//   /states      controller state (index into state_names), carrying, declared telemetry
//   /items       every item: id, source, position, carried, carrier
//   /deliveries  the messages delivered into the frames of the tick: receiver, sender, range,
//                bearing, payload, and the tick's comm counts (from tick 1 on)
//   /metrics     the timeseries.csv row, one per simulated second
// Log and publish times are simulated time (tick x dt_s) in ns. The metadata record
// "swarm.run" holds the resolved scenario, seed, dt_s, robot count, controller, telemetry
// declaration and metric columns. Poses, item positions and telemetry numbers are held exactly
// (the fewest digits that read back to the same value; poses as float32, which Box2D's are), so
// a recording holds every pose to the bit; odometry, range and bearing to 1e-6 (m, rad).

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"
#include "swarm/robot/items.h"
#include "swarm/recording/mcap.h"

namespace swarm {

/// Version of the channel layout in recording.mcap (the "format_version" metadata key).
inline constexpr int kRecordingFormatVersion = 1;

/// The most robots a recording's swarm.run may state (the scenario's own limit on
/// robots.count): a reader sizes each tick's arrays by it.
inline constexpr std::size_t kRecordingMaxRobots = 100000;
/// The most JSON values (counted as the commas, brackets and braces of its text) one message
/// may hold, checked before it is parsed (a parsed value takes 16 to 100 bytes): about
/// 400 000 deliveries in one tick, or 700 000 robots' poses.
inline constexpr std::size_t kRecordingMaxMessageValues = std::size_t{1} << 21;

/// The run a recording belongs to: its "swarm.run" metadata record.
struct RecordingInfo {
  std::string scenario_yaml;                ///< the scenario as resolved (scenario.resolved.yaml)
  std::uint64_t seed = 0;                   ///< run seed
  double dt_s = 0.1;                        ///< tick length, s
  std::size_t robots = 0;                   ///< robot count
  std::string controller;                   ///< controller name
  TelemetrySpec telemetry;                  ///< what /states carries besides state and carrying
  std::vector<std::string> metric_columns;  ///< /metrics keys after tick and time_s, in order
};

/// One tick of a recording, as read back.
struct RecordedTick {
  Tick tick = 0;                       ///< the tick
  double time_s = 0.0;                 ///< tick x dt_s, s
  std::vector<Pose> poses;             ///< by robot id, world frame
  std::vector<Telemetry> telemetry;    ///< by robot id (state, odometry, numbers, lists)
  std::vector<std::uint8_t> carrying;  ///< by robot id: 1 when holding an item
  std::vector<Item> items;             ///< every item, in the world's order
  bool has_deliveries = false;         ///< a /deliveries message came for this tick
  Deliveries deliveries;               ///< inbox[r]: what robot r receives in this tick's frame
  nlohmann::json metrics;              ///< the /metrics message of this tick, or null
};

/// Writes recording.mcap, tick by tick. Throws std::runtime_error when it cannot write.
class RecordingWriter {
 public:
  /// Creates `path` for the run `info` describes.
  RecordingWriter(const std::string& path, const RecordingInfo& info,
                  McapCompression compression = McapCompression::kZstd);
  /// Tick t's deliveries: `d.inbox[r]` the messages robot r receives in its frame of tick t.
  void write_deliveries(Tick t, const Deliveries& d);
  /// Tick t: poses and carrying flags by robot id, the controllers' telemetry (by robot id,
  /// may be shorter), every item.
  void write_tick(Tick t, const std::vector<Pose>& poses, const std::vector<Telemetry>& telemetry,
                  const std::vector<std::uint8_t>& carrying, const std::vector<Item>& items);
  /// Tick t's metrics row: `values[k]` (text, as in timeseries.csv) of info.metric_columns[k].
  void write_metrics(Tick t, const std::vector<std::string_view>& values);
  /// Completes the file.
  void close() { mcap_.close(); }
  /// Bytes written so far.
  std::uint64_t bytes_written() const { return mcap_.bytes_written(); }

 private:
  void begin(Tick t);  // starts msg_ with tick and time_s
  std::uint64_t time_ns(Tick t) const;

  RecordingInfo info_;
  McapWriter mcap_;
  std::uint16_t poses_ = 0, states_ = 0, items_ = 0, deliveries_ = 0, metrics_ = 0;
  std::string msg_;  // scratch for one message
};

/// Reads recording.mcap (ours; any MCAP writer's file with the same channels). Throws McapError
/// naming the file and what is wrong: a swarm.run value that is missing or out of range, a
/// message whose fields are missing, of the wrong type, or of more robots than swarm.run says
/// (arrays of a message are checked against each other and against swarm.run's robot count).
class RecordingReader {
 public:
  /// Opens `path` and reads its "swarm.run" metadata.
  explicit RecordingReader(const std::string& path);
  /// The run the recording belongs to.
  const RecordingInfo& info() const { return info_; }
  /// Messages on `topic` ("/poses", ...) from the file's statistics; 0 when none.
  std::uint64_t message_count(const std::string& topic) const;
  /// The underlying MCAP file.
  McapReader& mcap() { return mcap_; }
  /// Calls `fn` for every recorded tick, in order, once all of the tick's messages are read.
  void for_each_tick(const std::function<void(const RecordedTick&)>& fn);

 private:
  McapReader mcap_;
  std::string mcap_path_;
  RecordingInfo info_;
};

/// Writes the CSV recording `swarm run --record-csv` writes (recording.csv,
/// recording_items.csv, recording_messages.csv, and recording_telemetry.csv when the
/// controller declares numbers) from the recording at `mcap_path` into `out_dir`, byte for
/// byte; the paths written. The files are written under temporary names (NAME.partial) and
/// renamed only once the whole recording was read and written, recording.csv last: on any
/// error (McapError for the recording, std::runtime_error for the output) nothing of this
/// export is left in `out_dir` and files of an earlier export stay as they were.
std::vector<std::string> export_recording_csv(const std::string& mcap_path,
                                              const std::string& out_dir);

}  // namespace swarm
