#pragma once
// What both social odometry controllers share: odometry, the social odometry memory and its
// handshake, the perfect-information oracle, and the navigation pieces of spec section 2
// (random walk, goal vector, long/short-range avoidance, wheel law).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "swarm/control/controller.h"
#include "swarm/control/navigation.h"
#include "swarm/control/odometry.h"
#include "swarm/control/social_odometry.h"
#include "swarm/robot/random.h"

namespace swarm {

/// Default random-walk period of the study-1 controllers, steps (15 s at 10 Hz).
constexpr int kStudy1TauSteps = 150;

/// Shared core of the social odometry controllers (one per robot; not a Controller itself).
///
/// Parameters (`controller.params`, both controllers):
/// - aggregation (string, "wa"): "fermi", "hs", "rs", "wa" or "pi" (spec 3.2).
/// - beta (double, 10.0): Fermi beta, m (confidences are in 1/m); the study does not give it.
/// - pi_source (int, 0): with "pi", index (scenario order) of the source the robots know.
/// - communicate (bool, true): run the handshake; false: robots learn areas only by sensing.
/// - encounter_gap_steps (int, 10; declared by study1_parameters() only, absent: 0): a
///   neighbour's answer about an area is aggregated once per encounter, which ends once the
///   neighbour has gone unperceived for this many ticks in a row (0: every answer is
///   aggregated; docs/social_odometry.md).
/// - wa_confidence ("mean" | "sum", "mean"; declared by study1_parameters() only): the
///   confidence Weighted Average gives the average: (c_j + c_i) / 2 as in spec 3.2, or c_j + c_i
///   (not the spec's; docs/social_odometry.md, section 7, says why it exists).
/// - nest_aggregation ("every_encounter" | "once_per_visit", "every_encounter"; declared by the
///   navigation controller only): once_per_visit aggregates, per nest visit, only the last
///   source answer heard on the nest, when the robot leaves it (spec 3.5, NestAggregation).
/// - tau_steps (int, 10; study 1: 150), rho (double, 0.0): random walk of the explore state
///   (spec 2; the e-puck renews its direction every 5 tau steps); 150 is calibrated against
///   study 1's timing (docs/social_odometry.md).
/// - weight_goal, weight_long_range, weight_short_range (double, 1, 1, 3): w_g, w_l, w_s.
/// - avoidance_range_m (double, 1.0): D_M of long-range avoidance, m.
/// - base_speed_mps (double, -1.0): omega_b, m/s; negative means the robot's max speed.
/// - arrival_radius_m (double, 0.1): "reaching the estimate" means coming this close to it, m.
class SocialOdometryAgent {
 public:
  /// The shared parameters above, with their ranges.
  static std::vector<ParamSpec> parameters();
  /// parameters() with study 1's defaults: tau_steps 150, plus encounter_gap_steps (10) and
  /// wa_confidence ("mean").
  static std::vector<ParamSpec> study1_parameters();
  /// parameters() as the NSS controllers (studies 2 and 3) declare them: less the mechanism
  /// (aggregation, beta, pi_source: always the Weighted Average, or the oracle), rho defaulting
  /// to the correlated walk of spec `spec_section`.
  static std::vector<ParamSpec> nss_parameters(const char* spec_section);
  /// The shared core's parameters (as init() takes them) from an NSS controller's `params`:
  /// every key of parameters() taken from `params` when present, with the mechanism set to
  /// `aggregation` ("wa" or "pi") and `pi_source`.
  static nlohmann::json nss_core_params(const nlohmann::json& params, const char* aggregation,
                                        int pi_source);
  /// Telemetry numbers both controllers report: nest_x_m, nest_y_m, nest_confidence,
  /// source_x_m, source_y_m, source_confidence (odometric frame; confidence 0 = unknown).
  static std::vector<TelemetryValueSpec> estimate_numbers();
  /// Reads the shared parameters from `params` (all keys present); `who` names the controller
  /// in errors. Throws std::invalid_argument on a bad value.
  void init(const ControllerContext& context, const nlohmann::json& params, const char* who);
  /// Back to the state right after init(): same random stream, pose (0, 0, 0), nothing known.
  void reset();

  /// Opens a step: aggregates the answers of `frame` (with the previous odometric pose, when
  /// they were measured), integrates odometry, ages the estimates, feeds the ground sensor
  /// and, with "pi", overwrites both estimates with the true areas. Returns the crossings.
  AreaCrossings begin_step(const SensorFrame& frame);

  /// Unit goal vector towards the estimate of `area`, robot frame.
  Vec2 goal_to(Area area) const;
  /// Unit goal vector towards odometric direction `direction_rad`, robot frame.
  Vec2 goal_along(double direction_rad) const;
  /// Distance from the robot to the estimate of `area`, m.
  double distance_to(Area area) const;
  /// True when the robot is within arrival_radius_m of the estimate of `area`.
  bool reached(Area area) const;
  /// Random-walk goal, robot frame (steps the walk).
  Vec2 walk_goal() { return walk_.step(rng_, odometry_.pose().theta_rad); }
  /// Wheel speeds (left, right, m/s) for `goal` plus avoidance; short-range avoidance is left
  /// out when `short_range` is false (e.g. when driving into an item to grab it).
  std::pair<double, double> drive(const Vec2& goal, const SensorFrame& frame,
                                  bool short_range = true) const;
  /// A command for `frame` with wheel speeds and, when communicating, the handshake message
  /// calling for `needs` (kNeed* bits), sharing every known area when `share_all`.
  ActuatorCommand command(const SensorFrame& frame, const std::pair<double, double>& wheels,
                          std::uint8_t needs, bool share_all);
  /// Needs bits for the areas not known.
  std::uint8_t missing() const;
  /// Fills `out` with state, odometric pose, the estimate_numbers() and then `count` (the
  /// controller's own number: round trips, items delivered).
  void fill_telemetry(Telemetry& out, int state, std::uint32_t count) const;

  /// The memory (estimates in the odometric frame).
  SocialOdometryMemory& memory() { return memory_; }
  /// The memory, read-only.
  const SocialOdometryMemory& memory() const { return memory_; }
  /// Odometric pose, after the last begin_step().
  const Pose& pose() const { return odometry_.pose(); }
  /// The controller's random stream.
  Rng& rng() { return rng_; }
  /// The context given to init().
  const ControllerContext& context() const { return context_; }
  /// The wheel law in use (base speed omega_b).
  const WheelLaw& wheel_law() const { return law_; }
  /// The aggregation mechanism.
  Aggregation aggregation() const { return aggregation_; }

 private:
  void apply_oracle(const SensorFrame& frame);

  ControllerContext context_;
  Aggregation aggregation_ = Aggregation::kWeightedAverage;
  double beta_ = 10.0;
  int pi_source_ = 0;
  bool communicate_ = true;
  RandomWalk walk_{10, 0.0};
  DirectionWeights weights_;
  WheelLaw law_;
  double avoidance_range_m_ = 1.0;
  double arrival_radius_m_ = 0.1;
  Rng rng_;
  Odometry odometry_;
  SocialOdometryMemory memory_;
};

}  // namespace swarm
