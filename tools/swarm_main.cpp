// The `swarm` command line: run, check and bench scenarios.

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "child_process.h"
#include "experiment.h"
#include "export.h"
#include "launch.h"
#include "swarm/control/controller.h"
#include "swarm/idl/participant_ids.h"
#include "swarm/robot/command_line.h"
#include "swarm/robot/exit_codes.h"
#include "swarm/run/simulation.h"
#include "swarm/scenario/scenario.h"
#include "swarm/view/view_command.h"

namespace fs = std::filesystem;
extern char** environ;

namespace {

// Prints a one-line progress bar on stderr when it is a terminal, at most 5 times a second.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label) : label_(std::move(label)), tty_(isatty(2)) {}
  void update(std::uint64_t done, std::uint64_t total) {
    if (!tty_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done != total && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double frac = total ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
    const int width = 30;
    std::string bar(static_cast<std::size_t>(frac * width), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %3.0f%% tick %llu/%llu  %.0f s left ", label_.c_str(),
                 bar.c_str(), frac * 100, static_cast<unsigned long long>(done),
                 static_cast<unsigned long long>(total), eta);
    if (done == total) std::fprintf(stderr, "\n");
  }

 private:
  std::string label_;
  bool tty_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_{};
};

void print_scenario_error(const swarm::ScenarioError& e) {
  std::cerr << "error: invalid scenario (" << e.issues().size() << " problem"
            << (e.issues().size() == 1 ? "" : "s") << "):\n"
            << e.what();
}

struct ScenarioArgs {
  std::string path;
  std::vector<std::string> sets;
  std::optional<std::uint64_t> seed;
  std::optional<double> duration_s;

  void add_to(CLI::App* app) {
    app->add_option("scenario", path, "Scenario file (YAML)")->required();
    app->add_option("--set", sets, "Override a scenario value: key.path=value (repeatable)");
    swarm::add_seed_option(*app, seed, "Run seed (same as --set seed=N)");
    app->add_option("--duration", duration_s, "Simulated duration in seconds");
  }
  swarm::Scenario load() const {
    std::vector<std::string> all = sets;
    if (seed) all.push_back("seed=" + std::to_string(*seed));
    if (duration_s) all.push_back(swarm::duration_override(*duration_s));
    return swarm::load_scenario(path, all);
  }
};

int cmd_run(const ScenarioArgs& args, std::string out, int threads, bool record,
            bool record_csv) {
  const swarm::Scenario sc = args.load();
  if (out.empty()) {
    out = "runs/" + fs::path(args.path).stem().string() + "-seed" + std::to_string(sc.seed);
  }
  swarm::RunOptions opt;
  opt.out_dir = out;
  opt.threads = threads;
  opt.record_mcap = record;
  opt.record = record_csv;
  ProgressBar bar(fs::path(args.path).stem().string());
  opt.on_progress = [&](std::uint64_t d, std::uint64_t t) { bar.update(d, t); };
  const nlohmann::json s = swarm::run_in_process(sc, opt);
  std::printf("%s: %d robots, %.0f s simulated in %.2f s wall (%.0f robot-steps/s, %.1fx real time)\n",
              out.c_str(), s["robots"].get<int>(), s["sim_time_s"].get<double>(),
              s["wall_time_s"].get<double>(), s["robot_steps_per_s"].get<double>(),
              s["real_time_factor"].get<double>());
  std::printf("trajectory_hash %s; results in %s/summary.json\n",
              s["trajectory_hash"].get<std::string>().c_str(), out.c_str());
  return 0;
}

// `swarm check --list-params NAME`: a controller's declarations, as a table.
int cmd_list_params(const std::string& name) {
  const auto controller = swarm::make_controller(name);
  if (!controller) {
    std::string known;
    for (const auto& n : swarm::controller_names()) known += (known.empty() ? "" : ", ") + n;
    std::cerr << "swarm check: no controller named '" << name << "' (known: " << known << ")\n";
    return swarm::kExitBadInput;
  }
  std::printf("controller %s: parameters (controller.params.*)\n", name.c_str());
  std::printf("  %-22s %-8s %-10s %-24s %-6s %s\n", "name", "type", "default", "allowed", "unit",
              "meaning");
  for (const swarm::ParamSpec& p : controller->parameters()) {
    const nlohmann::json& d = p.default_value;
    const char* type = d.is_boolean() ? "bool" : d.is_number_integer() ? "int"
                       : d.is_number()                                 ? "number"
                       : d.is_string()                                 ? "string"
                                                                       : "list";
    const std::string allowed = p.allowed().empty() ? "any" : p.allowed();
    std::printf("  %-22s %-8s %-10s %-24s %-6s %s\n", p.name.c_str(), type, d.dump().c_str(),
                allowed.c_str(), p.unit.empty() ? "-" : p.unit.c_str(), p.meaning.c_str());
  }
  const swarm::TelemetrySpec t = controller->telemetry_spec();
  std::string states;
  for (const auto& s : t.states) states += (states.empty() ? "" : ", ") + s;
  std::printf("telemetry states: %s%s\n", states.c_str(), t.odometry ? " (and its odometric pose)" : "");
  for (const auto* group : {&t.numbers, &t.lists}) {
    for (const swarm::TelemetryValueSpec& v : *group) {
      std::printf("telemetry %s %s in [%g, %g]%s%s: %s\n", group == &t.numbers ? "number" : "list",
                  v.name.c_str(), v.min, v.max, v.unit.empty() ? "" : " ", v.unit.c_str(),
                  v.meaning.c_str());
    }
  }
  std::string measures;
  for (const auto& m : controller->default_measures()) measures += " " + m;
  std::printf("default measures: motion messages items%s\n", measures.c_str());
  return 0;
}

// Runs `argv` as a child process; returns its exit status and peak resident memory (KiB).
int run_child(const std::vector<std::string>& argv, long& max_rss_kib) {
  std::vector<char*> cargs;
  for (const auto& a : argv) cargs.push_back(const_cast<char*>(a.c_str()));
  cargs.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, cargs[0], &actions, nullptr, cargs.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) < 0) return -1;
  max_rss_kib = usage.ru_maxrss;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<int> parse_list(const std::string& text) {
  std::vector<int> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stoi(item));
  return v;
}

int cmd_bench(const std::string& scenario, const std::string& robots, const std::string& threads,
              double duration, int repeat, const std::string& json_out) {
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const fs::path tmp = fs::temp_directory_path() / ("swarm-bench-" + std::to_string(getpid()));
  std::printf("benchmark: %s, %.0f s simulated per run, median of %d\n", scenario.c_str(), duration,
              repeat);
  std::printf("%8s %8s %16s %12s %14s %16s\n", "robots", "threads", "robot_steps/s", "real_time_x",
              "peak_rss_MiB", "KiB_per_robot");
  nlohmann::json rows = nlohmann::json::array();
  for (int n : parse_list(robots)) {
    for (int k : parse_list(threads)) {
      std::vector<double> rates;
      long rss = 0;
      for (int i = 0; i < repeat; ++i) {
        const fs::path out = tmp / (std::to_string(n) + "-" + std::to_string(k) + "-" + std::to_string(i));
        long r = 0;
        const int rc = run_child({self, "run", scenario, "--out", out.string(), "--threads",
                                  std::to_string(k), "--set", "robots.count=" + std::to_string(n),
                                  "--duration", std::to_string(duration)},
                                 r);
        if (rc != 0) {
          std::fprintf(stderr, "bench: run of %d robots failed (exit %d)\n", n, rc);
          return 1;
        }
        std::ifstream f(out / "summary.json");
        const nlohmann::json s = nlohmann::json::parse(f);
        rates.push_back(s["robot_steps_per_s"].get<double>());
        rss = std::max(rss, r);
      }
      std::sort(rates.begin(), rates.end());
      const double median = rates[rates.size() / 2];
      const double rtf = median / n / 10.0;
      std::printf("%8d %8d %16.0f %12.1f %14.1f %16.1f\n", n, k, median, rtf, rss / 1024.0,
                  static_cast<double>(rss) / n);
      std::fflush(stdout);
      rows.push_back({{"robots", n}, {"threads", k}, {"robot_steps_per_s", median},
                      {"real_time_factor", rtf}, {"peak_rss_mib", rss / 1024.0}});
    }
  }
  fs::remove_all(tmp);
  if (!json_out.empty()) std::ofstream(json_out) << rows.dump(2) << "\n";
  return 0;
}

// Distributed runs (swarm launch) of each agent count, `repeat` times: median ticks/s once
// running and median time from launch to the first tick, resident memory per agent process
// (mean over agents and runs, and the largest).
int cmd_bench_launch(const std::string& scenario, const std::string& agents, double duration,
                     int repeat, int domain, const std::string& json_out) {
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const fs::path tmp = fs::temp_directory_path() / ("swarm-bench-launch-" + std::to_string(getpid()));
  std::printf("distributed benchmark: %s, %.0f s simulated per run, median of %d, DDS domain %d\n",
              scenario.c_str(), duration, repeat, domain);
  std::printf("%8s %10s %16s %14s %18s %18s %10s\n", "agents", "ticks/s", "robot_steps/s",
              "first_tick_s", "agent_rss_mean_MiB", "agent_rss_max_MiB", "missed");
  nlohmann::json rows = nlohmann::json::array();
  for (int n : parse_list(agents)) {
    std::vector<double> rates, firsts;
    double rss_sum = 0, rss_max = 0;
    int rss_count = 0;
    unsigned long long missed = 0;
    for (int i = 0; i < repeat; ++i) {
      const fs::path out = tmp / (std::to_string(n) + "-" + std::to_string(i));
      long ignored = 0;
      const int rc = run_child({self, "launch", scenario, "--out", out.string(), "--domain",
                                std::to_string(domain), "--set", "robots.count=" + std::to_string(n),
                                "--set", "duration_s=" + std::to_string(duration)},
                               ignored);
      if (rc != 0) {
        std::fprintf(stderr, "bench: launch of %d agents failed (exit %d); logs kept in %s\n", n,
                     rc, out.c_str());
        return 1;
      }
      std::ifstream sf(out / "summary.json");
      const nlohmann::json s = nlohmann::json::parse(sf);
      std::ifstream lf(out / "launch.json");
      const nlohmann::json l = nlohmann::json::parse(lf);
      for (auto& [name, p] : l["processes"].items()) {
        if (name.rfind("robot_agent_", 0) != 0) continue;
        const double mib = p["max_rss_kib"].get<double>() / 1024.0;
        rss_sum += mib;
        rss_max = std::max(rss_max, mib);
        ++rss_count;
      }
      const double first = s["time_to_first_tick_s"].get<double>();
      const double running = std::max(1e-9, s["wall_time_s"].get<double>() - first);
      rates.push_back(s["ticks"].get<double>() / running);
      firsts.push_back(first);
      missed += s["missed_commands"].get<unsigned long long>();
      fs::remove_all(out);
    }
    std::sort(rates.begin(), rates.end());
    std::sort(firsts.begin(), firsts.end());
    const double tps = rates[rates.size() / 2];
    const double first = firsts[firsts.size() / 2];
    const double rss_mean = rss_count ? rss_sum / rss_count : 0.0;
    std::printf("%8d %10.1f %16.0f %14.2f %18.1f %18.1f %10llu\n", n, tps, tps * n, first, rss_mean,
                rss_max, missed);
    std::fflush(stdout);
    rows.push_back({{"agents", n}, {"ticks_per_s", tps}, {"ticks_per_s_runs", rates},
                    {"robot_steps_per_s", tps * n}, {"time_to_first_tick_s", first},
                    {"agent_rss_mean_mib", rss_mean}, {"agent_rss_max_mib", rss_max},
                    {"missed_commands", missed}});
  }
  fs::remove_all(tmp);
  if (!json_out.empty()) std::ofstream(json_out) << rows.dump(2) << "\n";
  return 0;
}

// `swarm WORD ...` where WORD is no command: named, with the commands there are (CLI11 would
// report that a subcommand is required).
std::optional<int> unknown_command(CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return std::nullopt;
  std::string names;
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == argv[1]) return std::nullopt;
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  std::cerr << "swarm: unknown command '" << argv[1] << "' (commands: " << names
            << "; swarm --help)\n";
  return swarm::kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  swarm::remember_command_line(argc, argv);  // launch's forked agents show their own
  CLI::App app{"swarmsim: foraging robot swarm simulator"};
  app.require_subcommand(1);

  ScenarioArgs run_args;
  std::string out;
  int threads = 1;
  bool record = false;
  CLI::App* run = app.add_subcommand("run", "Run a scenario in process and write its run directory");
  run_args.add_to(run);
  run->add_option("--out", out, "Run directory (default runs/<scenario>-seed<N>)");
  run->add_option("--threads", threads, "Threads (results do not depend on it)")
      ->check(CLI::Range(1, 256));
  run->add_flag("--record", record,
                "Also write recording.mcap: every pose, state, item and delivery, every tick "
                "(docs/recordings.md; swarm export RUN_DIR --csv gives the CSV recording)");
  bool record_csv = false;
  run->add_flag("--record-csv", record_csv,
                "Also write the CSV recording (recording.csv, recording_items.csv, ...) as the "
                "run goes");

  ScenarioArgs check_args;
  std::optional<std::string> list_params;
  CLI::App* check = app.add_subcommand(
      "check", "Validate a scenario and print it resolved, or list a controller's parameters");
  check->add_option("scenario", check_args.path, "Scenario file (YAML)");
  check->add_option("--set", check_args.sets, "Override a scenario value: key.path=value (repeatable)");
  swarm::add_seed_option(*check, check_args.seed, "Run seed (same as --set seed=N)");
  check->add_option("--duration", check_args.duration_s, "Simulated duration in seconds");
  check->add_option("--list-params", list_params,
                    "Print the parameters of CONTROLLER (name, type, default, allowed values, unit, "
                    "meaning), its telemetry and default measures, instead of checking a scenario")
      ->type_name("CONTROLLER");

  std::string bench_scenario = "scenarios/bench/random_walk.yaml";
  std::string bench_robots = "50,320,1000";
  std::string bench_threads = "1,2";
  double bench_duration = 60;
  int bench_repeat = 3;
  std::string bench_json;
  CLI::App* bench = app.add_subcommand("bench", "Time the in-process runner (robot-steps/s, memory)");
  bench->add_option("--scenario", bench_scenario, "Benchmark scenario")->capture_default_str();
  bench->add_option("--robots", bench_robots, "Robot counts, comma-separated")->capture_default_str();
  bench->add_option("--threads", bench_threads, "Thread counts, comma-separated")->capture_default_str();
  bench->add_option("--duration", bench_duration, "Simulated seconds per run")->capture_default_str();
  bench->add_option("--repeat", bench_repeat, "Runs per configuration (median reported)")
      ->capture_default_str();
  bench->add_option("--json", bench_json, "Also write the figures to this JSON file");
  std::string bench_launch;
  int bench_domain = 50;
  bench->add_option("--launch", bench_launch,
                    "Instead: distributed runs (swarm launch) of these agent counts, e.g. 10,50,100");
  bench->add_option("--domain", bench_domain, "DDS domain of the distributed runs")
      ->capture_default_str()
      ->check(CLI::Range(0, swarm::idl::kMaxDomainId));

  int clean_domain = 0;
  CLI::App* clean_shm = app.add_subcommand(
      "clean-shm", "Remove what the runs of a DDS domain left in /dev/shm on this host (fastdds shm "
                   "clean, dead port files, unheld lock files); swarm launch --hosts runs it on "
                   "each host when a run ends");
  clean_shm->add_option("--domain", clean_domain, "DDS domain")
      ->required()
      ->check(CLI::Range(0, swarm::idl::kMaxDomainId));

  swarm::ExperimentCommands experiment_commands;
  experiment_commands.add_to(app);
  swarm::LaunchCommand launch_command;
  launch_command.add_to(app);
  swarm::ExportCommand export_command;
  export_command.add_to(app);
  swarm::view::ViewCommand view_command;
  view_command.add_to(app);

  if (const auto rc = unknown_command(app, argc, argv)) return *rc;
  if (const auto rc = swarm::parse_command_line(app, argc, argv)) return *rc;
  try {
    if (const auto rc = experiment_commands.run()) return *rc;
    if (const auto rc = launch_command.run()) return *rc;
    if (const auto rc = export_command.run()) return *rc;
    if (const auto rc = view_command.run()) return *rc;
    if (*run) return cmd_run(run_args, out, threads, record, record_csv);
    if (*check) {
      if (list_params) return cmd_list_params(*list_params);
      if (check_args.path.empty()) {
        std::cerr << "swarm check: give a scenario file, or --list-params CONTROLLER\n";
        return swarm::kExitBadInput;
      }
      std::cout << swarm::to_yaml(check_args.load());
      return 0;
    }
    if (*clean_shm) {
      if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) {
        std::cerr << "clean-shm: 'fastdds shm clean' failed (is fastdds-tools installed?)\n";
      }
      swarm::idl::remove_stale_port_files(clean_domain);
      swarm::idl::remove_unheld_lock_files(clean_domain);
      return 0;
    }
    if (*bench) {
      if (!bench_launch.empty()) {
        return cmd_bench_launch(bench_scenario, bench_launch, bench_duration, bench_repeat, bench_domain,
                                bench_json);
      }
      return cmd_bench(bench_scenario, bench_robots, bench_threads, bench_duration, bench_repeat,
                       bench_json);
    }
  } catch (const swarm::ScenarioError& e) {
    print_scenario_error(e);
    return swarm::kExitBadInput;
  } catch (const swarm::BadInput& e) {
    std::cerr << "error: " << e.what() << "\n";
    return swarm::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return swarm::kExitFailed;
  }
  return swarm::kExitOk;
}
