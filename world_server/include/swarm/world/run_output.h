#pragma once
// The run directory every run writes, in-process or distributed: scenario.resolved.yaml,
// summary.json, timeseries.csv (one row per simulated second) and, optionally, recording.csv.

#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/world/world.h"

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

/// Accumulates swarm metrics tick by tick and writes the run directory.
class RunRecorder {
 public:
  /// `out_dir` empty: nothing is written, metrics are still kept. `record`: write recording.csv.
  RunRecorder(const Scenario& scenario, std::string out_dir, bool record);
  /// Observes the world at its current tick (call once at tick 0 and after every step), with
  /// the comm statistics of the tick just routed and each robot's controller telemetry.
  void observe(const World& world, const CommStats& comm, const std::vector<Telemetry>& telemetry);
  /// Builds summary.json (scalar fields plus `extra`), writes it and closes every file.
  nlohmann::json finish(double wall_time_s, const nlohmann::json& extra = {});
  /// The trajectory hash so far.
  std::string trajectory_hash() const { return hash_.hex(); }

 private:
  void write_row(const World& world);

  const Scenario& scenario_;
  std::string out_dir_;
  bool record_ = false;
  std::ofstream timeseries_;
  std::ofstream recording_;
  TrajectoryHash hash_;
  std::vector<Pose> last_poses_;
  Tick ticks_seen_ = 0;
  Tick per_second_ = 10;
  // Totals over the run and over the current second.
  CommStats total_;
  CommStats second_;
  double speed_sum_second_ = 0.0;
  Tick ticks_in_second_ = 0;
  double distance_total_m_ = 0.0;
};

/// Creates `dir` (and parents); throws std::runtime_error with the reason when it cannot.
void make_run_dir(const std::string& dir);

}  // namespace swarm
