#pragma once
// The in-process runner: world, comm model and controllers stepped in the tick order of the
// design (sense, control, route, actuate + physics), robots stepped on K threads.

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "swarm/control/controller.h"
#include "swarm/scenario/scenario.h"

namespace swarm {

/// How to run a scenario in process.
struct RunOptions {
  std::string out_dir;   ///< run directory to write; empty writes nothing
  int threads = 1;       ///< threads in all (>= 1); results do not depend on it
  bool record = false;   ///< also write the CSV recording (recording.csv, ...; every tick)
  bool record_mcap = false;  ///< also write recording.mcap (docs/recordings.md)
  /// Called after each tick with (ticks done, ticks in all); may be empty.
  std::function<void(std::uint64_t, std::uint64_t)> on_progress;
};


/// Runs `scenario` to its end and returns summary.json's content.
nlohmann::json run_in_process(const Scenario& scenario, const RunOptions& options);

}  // namespace swarm
