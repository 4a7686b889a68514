// bench_recording: what recording.mcap costs. Runs a scenario in process (default: the
// benchmark scenario, 1000 robots, 60 s = 600 ticks) without a recording, with --record
// (recording.mcap) and with --record-csv, `repeat` times each, and prints the median wall times,
// the recording's share of the run time, the file sizes, and the time to write the recording
// alone (re-encoding the recorded ticks, no simulation), to read it back and to export it to CSV.
// Figures go into docs/performance.md with the machine they were measured on.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/recording/mcap_recording.h"
#include "swarm/scenario/scenario.h"
#include "swarm/run/simulation.h"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

std::uintmax_t csv_bytes(const fs::path& dir) {
  std::uintmax_t n = 0;
  for (const auto& f : fs::directory_iterator(dir)) {
    const std::string name = f.path().filename().string();
    if (name.rfind("recording", 0) == 0 && f.path().extension() == ".csv") n += f.file_size();
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The cost of recording.mcap: run time, file size, write, read and export times"};
  std::string scenario = "scenarios/bench/random_walk.yaml";
  int robots = 1000;
  double duration = 60;
  int threads = 2;
  int repeat = 3;
  std::string json_out;
  app.add_option("--scenario", scenario, "Scenario")->capture_default_str();
  app.add_option("--robots", robots, "Robots")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--duration", duration, "Simulated seconds")->capture_default_str();
  app.add_option("--threads", threads, "Threads of the run")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--repeat", repeat, "Runs per mode (median reported)")->capture_default_str()->check(CLI::Range(1, 100));
  app.add_option("--json", json_out, "Also write the figures to this JSON file");
  CLI11_PARSE(app, argc, argv);

  const swarm::Scenario sc = swarm::load_scenario(
      scenario, {"robots.count=" + std::to_string(robots), swarm::duration_override(duration)});
  const fs::path tmp = fs::temp_directory_path() / ("swarm-bench-recording-" + std::to_string(::getpid()));
  std::printf("recording benchmark: %s, %d robots, %g s simulated (%llu ticks), %d threads, "
              "median of %d\n",
              scenario.c_str(), robots, duration, static_cast<unsigned long long>(sc.ticks()),
              threads, repeat);
  struct Mode {
    const char* name;
    bool mcap, csv;
    std::vector<double> wall;
    std::uintmax_t bytes = 0;
  };
  std::vector<Mode> modes = {{"none", false, false, {}}, {"mcap", true, false, {}}, {"csv", false, true, {}}};
  for (int i = 0; i < repeat; ++i) {
    for (Mode& m : modes) {  // interleaved, so that a busy spell of the machine hits every mode
      const fs::path out = tmp / (std::string(m.name) + std::to_string(i));
      swarm::RunOptions opt;
      opt.out_dir = out.string();
      opt.threads = threads;
      opt.record_mcap = m.mcap;
      opt.record = m.csv;
      const auto start = Clock::now();
      swarm::run_in_process(sc, opt);
      m.wall.push_back(seconds_since(start));
      if (m.mcap) m.bytes = fs::file_size(out / "recording.mcap");
      if (m.csv) m.bytes = csv_bytes(out);
      if (i + 1 < repeat || !m.mcap) fs::remove_all(out);
    }
  }
  const double base = median(modes[0].wall);
  std::printf("%8s %12s %16s %14s\n", "mode", "wall_s", "share_of_run_%", "file_MB");
  nlohmann::json rows = nlohmann::json::object();
  for (const Mode& m : modes) {
    const double w = median(m.wall);
    const double share = w > 0 ? 100.0 * (w - base) / w : 0.0;
    std::printf("%8s %12.2f %16.1f %14.2f\n", m.name, w, share, static_cast<double>(m.bytes) / 1e6);
    rows[m.name] = {{"wall_s", w}, {"wall_s_runs", m.wall}, {"share_of_run_pct", share},
                    {"file_mb", static_cast<double>(m.bytes) / 1e6}};
  }

  // The recording alone: read the last MCAP back, write its ticks again (encoding, zstd,
  // writing: what the run pays), export it to CSV.
  const fs::path mcap = tmp / ("mcap" + std::to_string(repeat - 1)) / "recording.mcap";
  std::vector<swarm::RecordedTick> ticks;
  auto start = Clock::now();
  swarm::RecordingReader reader(mcap.string());
  reader.for_each_tick([&](const swarm::RecordedTick& t) { ticks.push_back(t); });
  const double read_s = seconds_since(start);
  std::vector<double> writes;
  for (int i = 0; i < repeat; ++i) {
    start = Clock::now();
    swarm::RecordingWriter w((tmp / "rewrite.mcap").string(), reader.info());
    std::vector<std::string_view> cells;
    for (const swarm::RecordedTick& t : ticks) {
      if (t.has_deliveries) w.write_deliveries(t.tick, t.deliveries);
      w.write_tick(t.tick, t.poses, t.telemetry, t.carrying, t.items);
    }
    w.close();
    writes.push_back(seconds_since(start));
  }
  const double write_s = median(writes);
  start = Clock::now();
  swarm::export_recording_csv(mcap.string(), (tmp / "export").string());
  const double export_s = seconds_since(start);
  std::printf("writing the recording alone (encode, zstd, write; no simulation): %.2f s = %.1f %% "
              "of the run without recording (%.2f s)\n",
              write_s, base > 0 ? 100.0 * write_s / base : 0.0, base);
  std::printf("reading it back (our reader, every tick decoded): %.2f s; export to CSV: %.2f s\n",
              read_s, export_s);
  rows["write_alone_s"] = write_s;
  rows["write_alone_share_pct"] = base > 0 ? 100.0 * write_s / base : 0.0;
  rows["read_s"] = read_s;
  rows["export_csv_s"] = export_s;
  rows["robots"] = robots;
  rows["ticks"] = sc.ticks();
  rows["threads"] = threads;
  fs::remove_all(tmp);
  if (!json_out.empty()) std::ofstream(json_out) << rows.dump(2) << "\n";
  return 0;
}
