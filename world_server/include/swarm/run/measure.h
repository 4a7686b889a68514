#pragma once
// Measures: plugins that observe a run tick by tick (true poses, telemetry, items, messages)
// and contribute timeseries.csv columns, summary.json fields and files of their own. The general
// measures (motion, messages, items) run in every run; a scenario chooses the others
// (`measures: [...]`, by default the controller's default_measures()). Plain data only: no Box2D.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"
#include "swarm/robot/items.h"

namespace swarm {

struct Scenario;

/// What a measure is told before the first observation.
struct MeasureContext {
  const Scenario& scenario;        ///< the resolved scenario
  const TelemetrySpec& telemetry;  ///< the shape of the controller's telemetry
  std::string out_dir;             ///< run directory for files of its own; empty: write none
};

/// One observation: at tick 0, then after every step.
struct Observation {
  Tick tick = 0;                           ///< the world's tick; `poses` are of this tick
  const std::vector<Pose>& poses;          ///< true poses by robot id, world frame
  /// True poses when the telemetry was made: the control step of tick - 1 sensed them
  /// (at tick 0, `poses`).
  const std::vector<Pose>& sensed_poses;
  Tick sensed_tick = 0;                    ///< the tick of `sensed_poses`
  const std::vector<Telemetry>& telemetry;  ///< by robot id, after the last control step
  const std::vector<Item>& items;          ///< every item present, creation order
  const ItemStats& item_stats;             ///< item counts since the start, per source
  const CommStats& comm;                   ///< messages of the tick just routed (0 at tick 0)
};

/// A measure of a run. One instance per run.
class Measure {
 public:
  virtual ~Measure() = default;
  /// Telemetry numbers this measure reads; a scenario choosing it with a controller that does
  /// not declare them is refused.
  virtual std::vector<std::string> required_numbers() const { return {}; }
  /// Called once before the first observation; may open files of its own in `out_dir`.
  virtual void start(const MeasureContext& context) = 0;
  /// Its timeseries.csv columns, in order (after start()).
  virtual std::vector<std::string> columns() const { return {}; }
  /// Observes one tick.
  virtual void observe(const Observation& observation) = 0;
  /// Appends the current second's values for columns(), each as ",value"; a new second starts.
  virtual void append_row(std::string& /*row*/) {}
  /// Adds its fields to summary.json.
  virtual void summarize(nlohmann::json& /*summary*/) const {}
  /// Closes its files.
  virtual void finish() {}
  /// True once the measure has seen what it needs and the run may end (checked after each
  /// observation; e.g. a vocabulary that converged). The run then ends after that tick.
  virtual bool done() const { return false; }
};

/// Makes a measure.
using MeasureFactory = std::function<std::unique_ptr<Measure>()>;
/// The measures every run has, in column order: "motion", "messages", "items".
const std::vector<std::string>& general_measures();
/// A measure by registry name (general ones included); nullptr when unknown.
std::unique_ptr<Measure> make_measure(const std::string& name);
/// Names a scenario may list under `measures` (registered, not general), sorted.
std::vector<std::string> measure_names();
/// Adds a measure under `name` (a study's or a test's registration); false if taken.
bool register_measure(const std::string& name, MeasureFactory factory);
/// The studies' measures by name (world_server/src/measures/registry.cpp: a line per measure).
std::map<std::string, MeasureFactory> built_in_study_measures();

/// Appends `v` to `row` with printf format `format` (a row helper for measures).
void append_value(std::string& row, const char* format, double v);
/// Appends ",N" to `row`.
void append_count(std::string& row, std::uint64_t v);

}  // namespace swarm
