#pragma once
// A scenario: everything that defines one run (spec sections 1-6), loaded from YAML.

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/control/controller.h"
#include "swarm/robot/robot_spec.h"
#include "swarm/robot/types.h"

namespace swarm {

/// How the robots' start poses are drawn.
struct Placement {
  std::string shape = "disc";  ///< "disc", "square" or "poses"
  Vec2 center{0.0, 0.0};       ///< centre of the disc or square, world frame, m
  double radius_m = 4.0;       ///< disc radius, m
  double side_m = 1.0;         ///< square side, m
  std::vector<Pose> poses;     ///< explicit poses ("poses": one per robot)
};

/// The robots of a run: kind, count, body parameters, placement.
struct RobotsConfig {
  int count = 50;              ///< number of robots
  RobotSpec spec;              ///< body and sensor parameters (kind defaults, overridable)
  bool wheel_noise = true;     ///< multiply applied wheel speeds by N(1, sigma)
  Placement placement;         ///< start poses
};

/// The arena: a walled circle or an open plane.
struct ArenaConfig {
  std::string shape = "circle";  ///< "circle" (walls) or "open" (no walls)
  double radius_m = 5.0;         ///< wall radius for "circle", m
  int wall_segments = 64;        ///< polygon segments approximating the circular wall
};

/// A painted disc on the floor (nest: black; painted source: grey).
struct AreaConfig {
  Vec2 center{0.0, 0.0};  ///< centre, world frame, m
  double radius_m = 0.5;  ///< radius, m
};

/// A source: a grey painted disc or a cluster of items.
struct SourceConfig {
  std::string type = "painted";   ///< "painted" or "items"
  Vec2 center{3.0, 0.0};          ///< centre, world frame, m (derived when distance_m is set)
  std::optional<double> distance_m;  ///< distance from the nest centre, m (with angle_rad)
  double angle_rad = 0.0;            ///< direction from the nest centre, rad (YAML: a number or a
                                     ///< range [lo, hi] drawn from the seed; resolved: the draw)
  double radius_m = 0.5;          ///< painted radius (grey disc drawn for both types), m
  double spread_sigma_m = 0.35;   ///< items: std. dev. of the Gaussian spread, m
  double min_spacing_m = 0.14;    ///< items: minimum centre-to-centre distance, m
  int max_items = 30;             ///< items: most items present at once
  int initial_items = -1;         ///< items: at start (-1 = max_items)
  double rate_per_s = 0.05;       ///< items: Bernoulli regeneration probability per second
  bool infinite = false;          ///< items: a grabbed item is replaced at once
  double item_radius_m = 0.05;    ///< items: cylinder radius, m
};

/// The controller every robot runs.
struct ControllerConfig {
  std::string name = "random_walk";                  ///< registry name
  nlohmann::json params = nlohmann::json::object();  ///< all parameters, defaults explicit
};

/// Box2D stepping.
struct PhysicsConfig {
  int substeps = 10;              ///< physics steps per tick
  int velocity_iterations = 4;    ///< Box2D velocity iterations per step
  int position_iterations = 2;    ///< Box2D position iterations per step
  /// Box2D continuous collision (time of impact) of robots against static bodies (items, walls).
  /// Off by default: a robot moves at most max_speed_mps * dt_s / substeps in one step, less than
  /// any body's radius (the scenario check refuses a set-up where it is not), so discrete contacts
  /// cannot tunnel; time of impact was 63 % of a crowded run (docs/performance.md).
  bool continuous = false;
};

/// Clock of a distributed run (the in-process runner is always as fast as possible).
struct ClockConfig {
  std::string mode = "lockstep";  ///< "lockstep" or "realtime"
  double speed = 1.0;             ///< realtime speed factor k (period dt/k)
  double step_deadline_s = 1.0;   ///< lockstep: wall time to wait for missing participants, s
};

/// One run, every value explicit after loading.
struct Scenario {
  std::uint64_t seed = 1;          ///< run seed; every random stream derives from it
  double duration_s = 60.0;        ///< simulated duration, s
  double dt_s = 0.1;               ///< control period, s
  RobotsConfig robots;             ///< the swarm
  ArenaConfig arena;               ///< walls
  AreaConfig nest;                 ///< the nest (black)
  /// The sources, in scenario order. YAML `sources_count: M` (or a range [lo, hi] drawn from
  /// the seed) pads the list to M by repeating its last entry and places source k at angle
  /// sources[0].angle_rad + k pi / M; resolved, the list is written expanded.
  std::vector<SourceConfig> sources;
  ControllerConfig controller;     ///< controller name and parameters
  /// Measures beyond the general ones (registry names); resolved: the controller's
  /// default_measures() when the file names none.
  std::vector<std::string> measures;
  CommParams comm;                 ///< comm model parameters
  PhysicsConfig physics;           ///< Box2D stepping
  ClockConfig clock;               ///< distributed clock
  std::string source_file;         ///< where it was loaded from (not part of the scenario)

  /// Number of ticks in the run.
  Tick ticks() const;
};

/// One problem found in a scenario: where, which key, what.
struct ScenarioIssue {
  std::string file;      ///< scenario file path, or "--set" for a command-line override
  int line = 0;          ///< 1-based line, 0 when unknown
  std::string key_path;  ///< e.g. "robots.count" or "sources[0].rate_per_s"
  std::string message;   ///< what is wrong
};

/// Thrown by load_scenario with every problem found, not just the first.
class ScenarioError : public std::runtime_error {
 public:
  /// Builds the error from its issues.
  explicit ScenarioError(std::vector<ScenarioIssue> issues);
  /// Every problem, in file order.
  const std::vector<ScenarioIssue>& issues() const { return issues_; }

 private:
  std::vector<ScenarioIssue> issues_;
};

/// What the scenario reader checks a scenario's `measures` against, without depending on the
/// measures: the names a scenario may list and the telemetry numbers each one reads. The run
/// layer's measure registry provides it (world_server/src/run/measure.cpp).
struct MeasureCatalog {
  std::vector<std::string> names;  ///< registered measures a scenario may list, sorted
  /// The telemetry numbers measure `name` reads (a name of `names`).
  std::function<std::vector<std::string>(const std::string& name)> required_numbers;
};
/// The registered measures, as the scenario reader sees them.
MeasureCatalog measure_catalog();

/// Loads and validates a scenario file, applying `overrides` ("key.path=value") first.
/// Throws ScenarioError naming file, line and key path of every problem.
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});
/// Parses a scenario from YAML text; `name` is used in error messages.
Scenario parse_scenario(const std::string& yaml_text, const std::string& name,
                        const std::vector<std::string>& overrides = {});
/// Parses a scenario for a process that does not run its controller (the comm bridge): the
/// controller's name, parameters and measures are taken as written, unchecked (parameters are
/// left empty), so a bridge needs no controller registered to serve a run.
Scenario parse_scenario_without_controller(const std::string& yaml_text, const std::string& name);
/// A scenario text parsed once and resolved with many override lists (an experiment's runs):
/// resolve(o) is parse_scenario(text, name, o) without reading the text again.
class ParsedScenario {
 public:
  /// Parses `yaml_text`; throws ScenarioError when it is not YAML or not a map.
  ParsedScenario(const std::string& yaml_text, const std::string& name);
  /// The scenario with `overrides` applied; throws ScenarioError as parse_scenario does.
  Scenario resolve(const std::vector<std::string>& overrides) const;

 private:
  struct Tree;
  std::shared_ptr<const Tree> tree_;
  std::string name_;
};

/// The resolved scenario as YAML: every default explicit; loads back to the same scenario.
std::string to_yaml(const Scenario& scenario);

/// The robots' start poses, world frame: as listed (placement "poses"), or drawn uniformly in
/// the placement disc or square from the seed, each at least 2 radius + 1 cm from the others.
/// Throws std::runtime_error when they cannot all be placed (the loader reports that as a
/// problem of robots.count, so swarm check refuses what the world would).
std::vector<Pose> start_poses(const Scenario& scenario);

/// The override "duration_s=S" that sets the duration to `seconds` exactly (for --duration).
std::string duration_override(double seconds);

/// The context robot `id`'s controller starts with, in process and in an agent process alike.
ControllerContext controller_context(const Scenario& scenario, RobotId id);
/// True when the scenario's controller needs the oracle fields of its frames.
bool needs_true_pose(const Scenario& scenario);
/// Every robot's telemetry right after its controller's init(), by id (what a run observes at
/// tick 0, in process and distributed alike).
std::vector<Telemetry> initial_telemetry(const Scenario& scenario);
/// The shape of the scenario's controller's telemetry.
TelemetrySpec telemetry_spec(const Scenario& scenario);

}  // namespace swarm
