#pragma once
// The experiment runner: expands an experiment file (scenario, conditions, grid, replications)
// into seeded runs, runs them as `swarm run` child processes on J workers, resumes an
// interrupted sweep and writes results.csv; and the `plot` / `render` commands, which hand a
// run or experiment directory to the Python scripts of tools/plots. Format: docs/experiments.md.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace swarm {

/// A per-replication random value of an override: uniform in [low, high], drawn from the seed.
struct DrawSpec {
  std::string key;    ///< scenario key path, e.g. "sources[0].distance_m"
  double low = 0.0;   ///< lower bound
  double high = 1.0;  ///< upper bound
  int decimals = 3;   ///< the value is rounded to this many decimals
};

/// One named condition: its own scenario file and overrides.
struct ConditionSpec {
  std::string name;                                      ///< e.g. "SS"
  std::string scenario;                                  ///< scenario path, empty: the experiment's
  std::vector<std::pair<std::string, std::string>> set;  ///< overrides (key path, YAML value)
};

/// An experiment file as written (docs/experiments.md), paths resolved.
struct Experiment {
  std::string file;                                      ///< the experiment file
  std::string name;                                      ///< name (default: the file's stem)
  std::string description;                               ///< free text
  std::string scenario;                                  ///< default scenario path, resolved
  std::uint64_t base_seed = 1;                           ///< run seed = base_seed + replication
  int replications = 1;                                  ///< runs per condition
  std::vector<std::pair<std::string, std::string>> set;  ///< overrides of every run
  std::vector<ConditionSpec> conditions;                 ///< named conditions (may be empty)
  /// Grid keys (scenario key paths, or `$name` variables) and their values, file order.
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;
  /// Labelled grid values (a `$name` key given a map of label -> overrides): for such a key,
  /// the overrides of each label (key path, YAML value), applied with the label.
  std::map<std::string, std::map<std::string, std::vector<std::pair<std::string, std::string>>>>
      grid_sets;
  std::vector<DrawSpec> draws;                              ///< per-replication draws
  std::vector<std::pair<std::string, std::string>> derive;  ///< key path = expression
  int quick_replications = 2;                               ///< replications under --quick
  double quick_duration_s = 60.0;                           ///< duration under --quick, s
};

/// One run of an expanded experiment.
struct PlannedRun {
  std::string id;           ///< run id: "c<condition index>-r<replication>", e.g. c003-r0042
  std::string scenario;     ///< scenario file
  int condition_index = 0;  ///< index of the (condition, grid point) pair, 0-based
  int replication = 0;      ///< replication index, 0-based
  std::uint64_t seed = 0;   ///< run seed
  /// Condition columns of results.csv: condition name, grid values, drawn and derived values.
  std::vector<std::pair<std::string, std::string>> columns;
  std::vector<std::string> sets;  ///< the --set arguments of `swarm run`, in order
};

/// Loads an experiment file; throws std::runtime_error naming the file and the problem.
Experiment load_experiment(const std::string& path);

/// Expands `experiment` into runs, in run-id order; `quick` applies the quick settings.
std::vector<PlannedRun> expand_experiment(const Experiment& experiment,
                                          std::optional<int> replications, bool quick);

/// Options of `swarm experiment`.
struct ExperimentOptions {
  std::string file;                 ///< experiment file
  std::string out_dir;              ///< experiment directory
  int jobs = 0;                     ///< parallel runs; 0: one per core
  std::optional<int> replications;  ///< overrides the file's replication count
  bool quick = false;               ///< smoke pass: few replications, short runs
  bool dry_run = false;             ///< print the plan, run nothing
  std::string only;                 ///< only these runs: "K/N" (chunk K of N) or run ids a,b
  std::string emit;                 ///< "slurm" or "parallel": write a job file, run nothing
  std::optional<int> chunks;        ///< with emit: number of chunks
  std::optional<int> chunk_size;    ///< with emit: runs per chunk, at most
  bool merge = false;               ///< file is an experiment directory: merge its runs
};

/// Runs (or resumes) an experiment; returns the exit code (0 when every run succeeded).
int run_experiment(const ExperimentOptions& options);

/// Writes `out_dir`/results.csv from the run directories of `runs`; returns the rows written.
int write_results(const std::string& out_dir, const std::vector<PlannedRun>& runs);

/// True when the run directory holds a summary.json that parses (the last file a run writes).
bool run_complete(const std::filesystem::path& run_dir);

/// The runs of `runs` not complete in `out_dir`/runs/, in order; throws when a complete run's
/// run.json (scenario, seed, overrides) differs from its plan (`plan` names it in the message).
std::vector<const PlannedRun*> incomplete_runs(const std::string& out_dir,
                                               const std::vector<const PlannedRun*>& runs,
                                               const std::string& plan);

/// A temporary path next to `target`, unique to this host and process (chunks share a directory).
std::filesystem::path temporary_for(const std::filesystem::path& target);

/// The `experiment`, `plot` and `render` subcommands of the `swarm` command line.
class ExperimentCommands {
 public:
  /// Registers the subcommands on `app`.
  void add_to(CLI::App& app);
  /// Runs the parsed subcommand; empty when none of these was chosen.
  std::optional<int> run() const;

 private:
  CLI::App* experiment_ = nullptr;
  CLI::App* plot_ = nullptr;
  CLI::App* render_ = nullptr;
  CLI::App* model_ = nullptr;
  std::string model_study_;
  std::vector<std::string> model_args_;
  ExperimentOptions options_;
  std::string plot_dir_;
  std::string render_dir_;
  std::vector<double> render_at_s_;
};

}  // namespace swarm
