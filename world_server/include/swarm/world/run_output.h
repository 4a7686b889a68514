#pragma once
// The run directory every run writes, in-process or distributed: scenario.resolved.yaml,
// summary.json, timeseries.csv (one row per simulated second), switches.csv (robots changing
// source, study 1) and, optionally, recording.csv and recording_items.csv.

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

/// A point of a robot's odometric frame in world coordinates, for measurement only:
/// R(theta_true - theta_odo) (p - x_odo) + x_true, m.
Vec2 odometric_to_world(const Vec2& p_odometric, const Pose& odometry_pose, const Pose& true_pose);
/// The known estimate (confidence > 0) of `area` ("nest", "source") in `telemetry`, or nullptr.
const AreaEstimate* known_estimate(const Telemetry& telemetry, const char* area);
/// Spec 3.3 commitment: the index of the true source closest to the robot's source estimate
/// mapped to world coordinates, when it knows both nest and source and reports its odometric
/// pose; -1 (uncommitted) otherwise. `true_pose` is the robot's pose when `telemetry` was made.
int committed_source(const Telemetry& telemetry, const Pose& true_pose,
                     const std::vector<SourceConfig>& sources);
/// Distance between the robot's nest estimate mapped to world coordinates and `nest`, m;
/// negative when it has no nest estimate (or no odometric pose).
double nest_error(const Telemetry& telemetry, const Pose& true_pose, const Vec2& nest);

/// What the distributed shell counts of faults; all zero in process, so both runs write the same
/// summary fields.
struct RunFaults {
  nlohmann::json rejected_samples = nlohmann::json::object();  ///< dropped samples by reason
  std::vector<RobotId> robots_lost;          ///< robots whose agent was declared lost
  std::uint64_t missed_commands = 0;         ///< live robots' commands missing at a deadline
  std::uint64_t ticks_without_deliveries = 0;  ///< ticks stepped without the bridge's deliveries
};

/// Accumulates swarm metrics tick by tick and writes the run directory: scenario.resolved.yaml,
/// summary.json, timeseries.csv, switches.csv and, when recording, recording.csv and
/// recording_items.csv.
class RunRecorder {
 public:
  /// `out_dir` empty: nothing is written, metrics are still kept. `record`: write recording.csv
  /// and recording_items.csv.
  RunRecorder(const Scenario& scenario, std::string out_dir, bool record);
  /// Observes the world at its current tick (call once at tick 0 and after every step), with
  /// the comm statistics of the tick just routed and each robot's controller telemetry.
  /// Telemetry comes from the controllers' last step, which sensed the poses of the previous
  /// observation: commitment and nest error map estimates to the world with those poses.
  void observe(const World& world, const CommStats& comm, const std::vector<Telemetry>& telemetry);
  /// Builds summary.json (metrics, the final world and telemetry, `faults`, then `extra`),
  /// writes it and closes every file.
  nlohmann::json finish(double wall_time_s, const World& world,
                        const std::vector<Telemetry>& telemetry, const RunFaults& faults = {},
                        const nlohmann::json& extra = {});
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
  // Study-1 measures at the last observation.
  void measure(const World& world, const std::vector<Pose>& matched,
               const std::vector<Telemetry>& telemetry, Tick matched_tick);
  std::ofstream switches_file_;
  std::ofstream recording_items_;
  std::vector<int> committed_;                   // per robot: source index or -1
  std::vector<int> last_source_;                 // per robot: last source committed to, or -1
  std::vector<std::uint64_t> committed_counts_;  // per source
  std::uint64_t uncommitted_ = 0;
  std::uint64_t switches_ = 0;
  std::uint64_t round_trips_ = 0;
  double nest_error_sum_m_ = 0.0;
  std::uint64_t nest_error_robots_ = 0;
  std::vector<std::uint64_t> items_retrieved_;  // per source
  std::string row_;                             // scratch for a timeseries row
};

/// Creates `dir` (and parents); throws std::runtime_error with the reason when it cannot.
void make_run_dir(const std::string& dir);

}  // namespace swarm
