#pragma once
// Study 2's measure (honeybee load balancing, spec sections 4 and 7): commitment of every robot
// to each source, robots in the nest, items left and retrieved per source, discoveries and
// commitment switches.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "swarm/run/measure.h"
#include "swarm/scenario/scenario.h"
#include "swarm/measures/social_odometry/social_odometry_measure.h"

namespace swarm {

/// Spec 4 commitment: the index of the true source closest to the robot's source estimate
/// mapped to world coordinates (odometric_to_world at `true_pose`, its pose when the telemetry
/// was made) when it knows a source (confidence > 0; the nest need not be known); -1
/// (uncommitted) otherwise.
int nss_commitment(const Telemetry& telemetry, const EstimateNumbers& at, const Pose& true_pose,
                   const std::vector<SourceConfig>& sources);

/// Registry name "nss_foraging". Needs the telemetry numbers of EstimateNumbers and
/// "discoveries" (cumulative per robot; a new discovery is attributed to the source closest to
/// the robot's true position); "items_delivered" is not needed (items come from ItemStats).
///
/// Time series (one row per second; counts at the row's last tick unless said otherwise):
/// committed_source_<i>, uncommitted, in_nest (robots whose centre is in the nest disc),
/// items_left_source_<i> (items of source i on the ground), retrieved_per_s_source_<i> (items of
/// source i dropped in the nest during that second), commitment_switches (robots whose
/// commitment, U or a source, changed during that second).
///
/// Summary: committed_final [per source], uncommitted_final, items_retrieved [per source],
/// retrieval_rate_per_s (all sources, items/s over the last min(500 s, duration) of the run),
/// retrieval_rate_per_s_source [per source, same window], items_left_final [per source],
/// discoveries [per source], discovery_rate_per_s (all discoveries / duration),
/// in_nest_share_mean (robots in the nest / N, mean over every observed tick),
/// committed_share_mean (committed robots / N, mean over every observed tick),
/// recruitments, abandonments, empty_source_losses (the gains and losses of the committed
/// population besides discoveries: sums over the robots of the controller's cumulative
/// telemetry numbers of those names at the last observed tick; 0 when the controller declares
/// none), commitment_switches (count), commitment_switches_per_s (count / duration).
class NssForagingMeasure : public Measure {
 public:
  /// Registry name.
  static constexpr const char* kName = "nss_foraging";
  /// Window of retrieval_rate_per_s, s.
  static constexpr double kRateWindowS = 500.0;

  /// Estimate numbers and "discoveries".
  std::vector<std::string> required_numbers() const override;
  /// Reads sources, nest, dt and the telemetry layout.
  void start(const MeasureContext& context) override;
  /// See the class comment.
  std::vector<std::string> columns() const override;
  /// Commitment on the poses the telemetry was made at; nest occupancy on this tick's poses.
  void observe(const Observation& observation) override;
  /// The current second's values.
  void append_row(std::string& row) override;
  /// See the class comment.
  void summarize(nlohmann::json& summary) const override;

 private:
  std::vector<SourceConfig> sources_;
  AreaConfig nest_;
  double dt_s_ = 0.1;
  double duration_s_ = 0.0;
  EstimateNumbers at_;
  int discoveries_at_ = -1;
  std::vector<int> last_commitment_;       // per robot: -1 uncommitted, else source
  std::vector<double> last_discoveries_;   // per robot
  bool first_ = true;
  std::vector<std::uint64_t> committed_;   // per source, now
  std::uint64_t uncommitted_ = 0;
  std::uint64_t in_nest_ = 0;
  std::vector<std::uint64_t> items_left_;  // per source, now
  std::vector<std::uint64_t> retrieved_;   // per source, cumulative
  std::vector<std::uint64_t> retrieved_row_start_;  // per source, at the start of the row
  std::vector<std::uint64_t> retrieved_at_window_;  // per source, at the window's start
  bool window_started_ = false;
  Tick window_start_tick_ = 0;
  Tick last_tick_ = 0;
  std::uint64_t switches_ = 0, switches_row_ = 0;
  std::vector<std::uint64_t> discoveries_;  // per source
  double in_nest_share_sum_ = 0.0;
  double committed_share_sum_ = 0.0;
  // Optional cumulative per-robot counts of the controller, summed in the summary.
  static constexpr std::array<const char*, 3> kCounts = {"recruitments", "abandonments",
                                                         "empty_source_losses"};
  std::array<int, 3> counts_at_{-1, -1, -1};
  std::array<std::vector<double>, 3> last_counts_;  // per count, per robot: last value
  std::uint64_t observations_ = 0;
};

}  // namespace swarm
