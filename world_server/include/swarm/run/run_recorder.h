#pragma once
// The run directory every run writes, in-process or distributed: scenario.resolved.yaml,
// summary.json, timeseries.csv (one row per simulated second), the measures' files and,
// optionally, recording.csv, recording_items.csv, recording_messages.csv and
// recording_telemetry.csv.

#include <cstdint>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/recording/mcap_recording.h"
#include "swarm/run/measure.h"
#include "swarm/physics/world.h"

namespace swarm {

/// Incremental 64-bit hash over the exact bits of every robot pose at every tick.
class TrajectoryHash {
 public:
  /// Folds all poses of one tick into the hash.
  void add(const std::vector<Pose>& poses);
  /// The hash as 16 lower-case hex digits.
  std::string hex() const;

 private:
  std::uint64_t h_ = 0x5bd1e9955bd1e995ULL;
};

/// What the distributed shell counts of faults; all zero in process, so both runs write the same
/// summary fields.
struct RunFaults {
  nlohmann::json rejected_samples = nlohmann::json::object();  ///< dropped samples by reason
  std::vector<RobotId> robots_lost;          ///< robots whose agent was declared lost
  std::vector<RobotId> robots_rejoined;      ///< robots a new agent took up again during the run
  std::uint64_t missed_commands = 0;         ///< live robots' commands missing at a deadline
  std::uint64_t ticks_without_deliveries = 0;  ///< ticks stepped without the bridge's deliveries
};

/// What a run records besides its metrics (both off by default).
struct RecordOptions {
  bool mcap = false;  ///< recording.mcap (docs/recordings.md): every pose, state, item, delivery
  bool csv = false;   ///< the CSV recording (recording.csv, recording_items.csv, ...) as it goes
};

/// Writes the run directory of a run, in process or distributed: scenario.resolved.yaml,
/// summary.json, timeseries.csv (time_s, tick, then each measure's columns, one row per
/// simulated second), the measures' own files and, when recording, recording.csv,
/// recording_items.csv, recording_messages.csv (`tick,receiver,senders`: the messages delivered
/// into the frames of `tick`, senders `;`-separated) and, when the controller declares numbers,
/// recording_telemetry.csv (`tick,robot,` then each declared number). The measures are the
/// general ones and the scenario's `measures`.
class RunRecorder {
 public:
  /// `out_dir` empty: nothing is written, metrics are still kept. `record.csv`: write the
  /// recording_*.csv files too; `record.mcap`: write recording.mcap (docs/recordings.md).
  RunRecorder(const Scenario& scenario, std::string out_dir, RecordOptions record);
  /// As before RecordOptions: `record` writes the CSV recording (recording_*.csv) only.
  RunRecorder(const Scenario& scenario, std::string out_dir, bool record)
      : RunRecorder(scenario, std::move(out_dir), RecordOptions{false, record}) {}
  ~RunRecorder();
  RunRecorder(const RunRecorder&) = delete;
  RunRecorder& operator=(const RunRecorder&) = delete;
  /// Observes the world at its current tick (call once at tick 0 and after every step), with
  /// the comm statistics of the tick just routed and each robot's controller telemetry.
  /// Telemetry comes from the controllers' last step, which sensed the poses of the previous
  /// observation: measures map estimates to the world with those poses. `deliveries`: the
  /// messages routed during the tick just stepped, which the robots receive in this tick's
  /// frames (recorded when recording; nullptr: none).
  void observe(const World& world, const CommStats& comm, const std::vector<Telemetry>& telemetry,
               const Deliveries* deliveries = nullptr);
  /// Builds summary.json (run fields, every measure's fields, the final states, `faults`, then
  /// `extra`), writes it and closes every file.
  nlohmann::json finish(double wall_time_s, const std::vector<Telemetry>& telemetry,
                        const RunFaults& faults = {}, const nlohmann::json& extra = {});
  /// True when a measure says the run may end (Measure::done()).
  bool done() const {
    for (const auto& m : measures_) {
      if (m->done()) return true;
    }
    return false;
  }
  /// The trajectory hash so far.
  std::string trajectory_hash() const { return hash_.hex(); }
  /// The shape of the controller's telemetry (state names for recordings).
  const TelemetrySpec& telemetry_spec() const { return telemetry_spec_; }

 private:
  void write_row(Tick tick);

  const Scenario& scenario_;
  std::string out_dir_;
  TelemetrySpec telemetry_spec_;
  std::vector<std::string> measure_names_;
  std::vector<std::unique_ptr<Measure>> measures_;
  std::ofstream timeseries_;
  std::ofstream recording_;
  std::ofstream recording_items_;
  std::ofstream recording_messages_;
  std::ofstream recording_telemetry_;
  TrajectoryHash hash_;
  std::vector<Pose> last_poses_;
  Tick ticks_seen_ = 0;
  Tick per_second_ = 10;
  std::string row_;  // scratch for a timeseries row
  std::unique_ptr<RecordingWriter> mcap_;  // recording.mcap, when recording it
  std::vector<std::uint8_t> carrying_;     // scratch: who holds an item
  std::vector<std::string_view> cells_;    // scratch: a timeseries row's measure cells
};

/// Creates `dir` (and parents); throws std::runtime_error with the reason when it cannot.
void make_run_dir(const std::string& dir);

}  // namespace swarm
