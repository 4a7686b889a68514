#include "export.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "swarm/recording/mcap_recording.h"

namespace fs = std::filesystem;

namespace swarm {

// The codes of every command (README.md, "Exit codes"): a recording that cannot be read is
// refused input, as `swarm view` refuses it; output that cannot be written is a failure.
constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;

void ExportCommand::add_to(CLI::App& app) {
  command_ = app.add_subcommand(
      "export", "Write a recorded run's recording.mcap in another format (--csv: the CSV recording)");
  command_->add_option("run_dir", run_dir_, "Run directory (with recording.mcap)")->required();
  command_->add_flag("--csv", csv_,
                     "Write recording.csv, recording_items.csv, recording_messages.csv (and "
                     "recording_telemetry.csv), as --record-csv writes them");
  command_->add_option("--out", out_, "Directory to write into (default: the run directory)");
}

std::optional<int> ExportCommand::run() const {
  if (!command_ || !*command_) return std::nullopt;
  if (!csv_) {
    std::fprintf(stderr, "swarm export: choose a format (--csv)\n");
    return kExitBadInput;
  }
  const fs::path mcap = fs::path(run_dir_) / "recording.mcap";
  if (!fs::exists(mcap)) {
    std::fprintf(stderr, "swarm export: %s not found (record the run with --record)\n",
                 mcap.string().c_str());
    return kExitBadInput;
  }
  const std::string out = out_.empty() ? run_dir_ : out_;
  try {
    for (const std::string& p : export_recording_csv(mcap.string(), out)) {
      std::printf("%s\n", p.c_str());
    }
  } catch (const McapError& e) {  // the recording: refused, nothing written
    std::fprintf(stderr, "swarm export: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {  // the output: cannot be written
    std::fprintf(stderr, "swarm export: %s\n", e.what());
    return kExitFailed;
  }
  return 0;
}

RenderRecording::RenderRecording(const std::string& run_dir) {
  const fs::path dir(run_dir);
  if (fs::exists(dir / "recording.mcap")) {
    std::string tmpl = (fs::temp_directory_path() / "swarm-render-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("cannot make a temporary directory");
    dir_ = tmpl;
    temporary_ = true;
    try {
      export_recording_csv((dir / "recording.mcap").string(), dir_);
    } catch (...) {  // no destructor runs for a constructor that throws
      std::error_code ec;
      fs::remove_all(dir_, ec);
      throw;
    }
  } else if (fs::exists(dir / "recording.csv")) {
    dir_ = run_dir;
  } else {
    throw std::runtime_error((dir / "recording.mcap").string() +
                             " not found (run with `swarm run ... --record`)");
  }
}

RenderRecording::~RenderRecording() {
  if (!temporary_) return;
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

}  // namespace swarm
