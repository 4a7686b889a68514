#pragma once
// `swarm export RUN_DIR --csv`: the CSV recording from a run's recording.mcap; and the CSV
// files `swarm render` draws from, exported into a temporary directory.

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

namespace swarm {

/// Registers `swarm export` on `app`; run() executes it when it was chosen.
class ExportCommand {
 public:
  /// Adds the subcommand and its options to `app`.
  void add_to(CLI::App& app);
  /// The exit code when `export` was parsed, else nothing.
  std::optional<int> run() const;

 private:
  CLI::App* command_ = nullptr;
  std::string run_dir_;
  std::string out_;
  bool csv_ = false;
};

/// The directory holding the CSV recording of `run_dir` for `swarm render`: a temporary one
/// the recording.mcap is exported into (removed with this object), or `run_dir` itself when it
/// has recording.csv but no recording.mcap (runs recorded before recording.mcap).
class RenderRecording {
 public:
  /// Throws std::runtime_error when `run_dir` has neither recording.
  explicit RenderRecording(const std::string& run_dir);
  ~RenderRecording();
  RenderRecording(const RenderRecording&) = delete;
  RenderRecording& operator=(const RenderRecording&) = delete;
  /// The directory with recording.csv (and recording_items.csv).
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  bool temporary_ = false;
};

}  // namespace swarm
