#include "launch.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "child_process.h"
#include "host_plan.h"
#include "swarm/agent/robot_agent_shell.h"
#include "swarm/idl/join_timeout.h"
#include "swarm/idl/participant_ids.h"
#include "swarm/idl/security_check.h"
#include "swarm/robot/command_line.h"
#include "swarm/robot/exit_codes.h"
#include "swarm/run/run_recorder.h"
#include "swarm/scenario/scenario.h"

namespace swarm {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

volatile sig_atomic_t g_interrupted = 0;

// Starts `argv` with stdout and stderr appended to `log`; returns its pid (throws on failure).
pid_t spawn_logged(const std::vector<std::string>& argv, const std::string& log) {
  return spawn_process(argv, -1, log, log);
}

// robot_agent's main, run in a child forked from launch (fork_process): the same code as the
// executable's, whose loggers are flushed before the child exits.
int forked_agent_main(int argc, char** argv) {
  const int rc = run_robot_agent(argc, argv);
  spdlog::shutdown();
  return rc;
}

// The world server's status.json (null until it is written).
nlohmann::json read_status(const fs::path& status_file) {
  std::ifstream in(status_file);
  if (!in) return nullptr;
  nlohmann::json s = nlohmann::json::parse(in, nullptr, false);
  return s.is_discarded() ? nlohmann::json(nullptr) : s;
}

// Prints the run's progress from the world server's status `s`.
void show_progress(const nlohmann::json& s, bool tty, Clock::time_point start) {
  if (!s.is_object()) return;
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  char line[200];
  if (s.value("phase", "") == "waiting") {
    std::snprintf(line, sizeof line, "waiting for agents: %d/%d joined (%.0f s)",
                  s.value("robots_joined", 0), s.value("robots_expected", 0), elapsed);
  } else {
    const double tick = s.value("tick", 0.0), total = std::max(1.0, s.value("ticks_total", 1.0));
    const int width = 30;
    std::string bar(static_cast<std::size_t>(tick / total * width), '#');
    bar.resize(width, '.');
    std::snprintf(line, sizeof line, "%s [%s] %3.0f%% tick %.0f/%.0f", s.value("phase", "").c_str(),
                  bar.c_str(), 100 * tick / total, tick, total);
  }
  if (tty) {
    std::fprintf(stderr, "\r%-78s", line);
  } else {
    std::fprintf(stderr, "%s\n", line);
  }
}

// Why the launch's process `name` failed: the last error in its log (logs/NAME.log; the
// firmware's own output, logs/NAME.out, has no level), or where to look.
std::string failure_reason(const std::string& logs, const std::string& name) {
  std::ifstream in(logs + name + ".log");
  const std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string mark = "] [error] ";
  const std::size_t at = log.rfind(mark);
  if (at == std::string::npos) return "see " + logs + name + ".log and .out";
  std::string why = log.substr(at + mark.size());
  while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
  constexpr std::size_t kMostChars = 4000;
  if (why.size() > kMostChars) why = why.substr(0, kMostChars) + " ...";
  return why;
}

// --firmware K=COMMAND values: robot -> COMMAND split on white space; throws saying what is wrong.
std::map<int, std::vector<std::string>> parse_firmware(const std::vector<std::string>& specs,
                                                       int robots) {
  std::map<int, std::vector<std::string>> out;
  for (const std::string& spec : specs) {
    const auto eq = spec.find('=');
    std::vector<std::string> words;
    std::istringstream in(eq == std::string::npos ? "" : spec.substr(eq + 1));
    for (std::string w; in >> w;) words.push_back(w);
    int k = -1;
    try {
      std::size_t used = 0;
      k = std::stoi(spec.substr(0, eq), &used);
      if (used != eq) k = -1;
    } catch (const std::exception&) {
      k = -1;
    }
    if (eq == std::string::npos || k < 0 || words.empty()) {
      throw std::runtime_error("--firmware " + spec + ": expected K=COMMAND (robot id, firmware command)");
    }
    if (k >= robots) {
      throw std::runtime_error("--firmware " + spec + ": the scenario has robots 0.." + std::to_string(robots - 1));
    }
    if (!out.emplace(k, words).second) throw std::runtime_error("--firmware: robot " + std::to_string(k) + " given twice");
  }
  return out;
}

}  // namespace

void LaunchCommand::add_to(CLI::App& app) {
  command_ = app.add_subcommand(
      "launch", "Distributed run on this machine: world server, comm bridge, one agent per robot");
  command_->add_option("scenario", scenario_, "Scenario file (YAML)")->required();
  command_->add_option("--set", sets_, "Override a scenario value: key.path=value (repeatable)");
  add_seed_option(*command_, seed_, "Run seed (same as --set seed=N)");
  command_->add_option("--duration", duration_s_, "Simulated duration in seconds");
  command_->add_option("--out", out_, "Run directory (default runs/<scenario>-seed<N>-launch)");
  command_->add_flag("--record", record_,
                     "Also write recording.mcap: every pose, state, item and delivery, every "
                     "tick (docs/recordings.md)");
  command_->add_flag("--record-csv", record_csv_,
                     "Also write the CSV recording (recording.csv, recording_items.csv, ...) as "
                     "the run goes");
  command_->add_option("--threads", threads_, "(swarm run only; refused here)")
      ->group("");  // hidden: accepted so that it can be refused with the reason
  command_->add_option("--domain", domain_, "DDS domain id (default $SWARM_DOMAIN or 0)");
  command_->add_option("--join-timeout", join_timeout_s_, idl::kJoinTimeoutHelp);
  command_->add_option("--lease", lease_s_, "A robot whose agent sends no command for this "
                                            "long during a run is lost, s")
      ->capture_default_str();
  command_->add_option("--firmware", firmware_,
                       "K=COMMAND: robot K is served by robot_gateway and that firmware command, "
                       "to which --link serial:PTY is appended (repeatable; docs/firmware.md)");
  command_->add_option("--hosts", hosts_,
                       "Inventory (YAML) of the hosts to spread the run over: how each is reached "
                       "(ssh or a command prefix), which runs world and bridge, which robots "
                       "(docs/hosts.md)");
  command_->add_option("--joining", joining_,
                       "Agents started and not yet joined at once (default " +
                           std::to_string(kJoiningPerCore) + " per core; 0: all at once)");
  command_->add_flag("--exec-agents", exec_agents_,
                     "Start each agent as a robot_agent program of its own (the default forks "
                     "them from this process, which holds the same code: a faster start, since "
                     "a new program loads Fast DDS afresh; docs/performance.md). Agents on other "
                     "hosts (--hosts) are always programs");
  command_->add_option("--security", security_,
                       "DDS Security: run every process with its credentials from this directory "
                       "(deploy/make_security.sh DIR N; deploy/README.md)");
}

std::optional<int> LaunchCommand::run() {
  if (!command_ || !*command_) return std::nullopt;
  if (threads_) {
    std::fprintf(stderr, "launch: --threads does not apply to a distributed run: every robot's "
                 "controller runs in its own process and the world server steps physics on one "
                 "thread (use swarm run --threads K in process)\n");
    return kExitBadInput;
  }
  std::vector<std::string> sets = sets_;
  if (seed_) sets.push_back("seed=" + std::to_string(*seed_));
  if (duration_s_) sets.push_back(duration_override(*duration_s_));
  const Scenario sc = load_scenario(scenario_, sets);  // errors exit 2 before anything starts
  std::map<int, std::vector<std::string>> firmware;
  try {
    firmware = parse_firmware(firmware_, sc.robots.count);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "launch: %s\n", e.what());
    return kExitBadInput;
  }
  std::string out =
      out_.empty() ? "runs/" + fs::path(scenario_).stem().string() + "-seed" + std::to_string(sc.seed) +
                         "-launch"
                   : out_;
  const fs::path bin = fs::read_symlink("/proc/self/exe").parent_path();
  std::optional<Inventory> inventory;  // --hosts: where each process runs
  if (!hosts_.empty()) {
    if (!firmware.empty()) {
      std::fprintf(stderr, "launch: --firmware does not go with --hosts yet (a gateway's serial "
                   "line is a pseudo-terminal of the launching machine)\n");
      return kExitBadInput;
    }
    try {
      inventory = load_inventory(hosts_, sc.robots.count, bin.string());
    } catch (const InventoryError& e) {
      std::fprintf(stderr, "error: invalid hosts file (%zu problem%s):\n%s", e.problems().size(),
                   e.problems().size() == 1 ? "" : "s", e.what());
      return kExitBadInput;
    }
    out = fs::absolute(out).string();  // a prefix may change the working directory (nsenter)
  }
  int domain = domain_;
  if (domain < 0) domain = std::getenv("SWARM_DOMAIN") ? std::atoi(std::getenv("SWARM_DOMAIN")) : 0;
  if (domain < 0 || domain > idl::kMaxDomainId) {
    std::fprintf(stderr, "launch: DDS domain %d is out of range 0..%d (each domain takes 1000 ports "
                 "from 7400)\n", domain, idl::kMaxDomainId);
    return kExitBadInput;
  }
  // More agent processes per core than were ever tried on our 2-core test machine (480 joined
  // there, in about 35 s): say so before starting them.
  constexpr int kAgentsPerCoreTried = 240;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (sc.robots.count > kAgentsPerCoreTried * cores) {
    std::fprintf(stderr,
                 "launch: warning: %d agent processes on %d cores: more per core than ever tried "
                 "(on 2 cores 480 agents joined in about 35 s; see docs/performance.md)\n",
                 sc.robots.count, cores);
  }
  // Every process's credentials, before any is started (with --hosts they are on the hosts).
  if (!security_.empty() && hosts_.empty()) {
    std::string problems;
    std::set<std::string> said;  // a shared file (ca.pem, governance.p7s) is named once
    for (int k = -2; k < sc.robots.count; ++k) {
      std::istringstream lines(idl::security_problems(security_, k == -2   ? "world"
                                                                 : k == -1 ? "bridge"
                                                                           : "agent_" + std::to_string(k)));
      for (std::string line; std::getline(lines, line);) {
        if (said.insert(line).second) problems += line + "\n";
      }
    }
    if (!problems.empty()) {
      std::fprintf(stderr,
                   "launch: --security %s: credentials missing or refused (deploy/make_security.sh "
                   "NEW_DIR %d makes a new set):\n%s",
                   security_.c_str(), sc.robots.count, problems.c_str());
      return kExitBadInput;
    }
  }
  make_run_dir(out + "/logs");
  fs::remove(fs::path(out) / "status.json");

  const std::string dom = std::to_string(domain), lease = std::to_string(lease_s_);
  const std::string logs = out + "/logs/";

  // Stale shared-memory segments of killed runs would otherwise pile up in /dev/shm. (The port
  // files this domain's dead processes left are the world server's to remove: it does so before
  // it opens its discovery port, and agents create their participants only after that.)
  if (system("fastdds shm clean >/dev/null 2>&1") != 0) {
    std::fprintf(stderr, "launch: 'fastdds shm clean' failed (is fastdds-tools installed?)\n");
  }

  struct sigaction sa {};
  sa.sa_handler = [](int) { g_interrupted = 1; };
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::unique_ptr<HostPlan> plan;
  if (inventory) plan = std::make_unique<HostPlan>(std::move(*inventory), out, domain);
  std::map<pid_t, std::string> children;
  std::map<std::string, std::string> gateway_links;  // gateway name -> its pty link
  nlohmann::json processes = nlohmann::json::object();  // name -> exit code and peak memory
  auto reap = [&](int flags) {
    int status = 0;
    rusage usage{};
    pid_t pid = wait4(-1, &status, flags, &usage);
    while (plan && plan->reaped(pid, status)) {  // one of the plan's own helpers
      if (flags & WNOHANG) return pid_t{0};
      pid = wait4(-1, &status, flags, &usage);
    }
    if (pid <= 0) return pid;
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    processes[children[pid]] = {{"exit_code", rc}, {"max_rss_kib", usage.ru_maxrss}};
    // A gateway's pty link goes with it, however it ended (a killed one cannot remove it): a
    // firmware never finds its way through it to a pseudo-terminal that another process has
    // since been given under the same /dev/pts number.
    if (const auto link = gateway_links.find(children[pid]); link != gateway_links.end()) {
      std::error_code ec;
      fs::remove(link->second, ec);
    }
    return pid;
  };
  // With --hosts, on `host`: the program from the host's bin directory, the log over ssh.
  // A robot_agent on this host (agent = true) is forked from launch unless --exec-agents.
  auto start_child = [&](const std::string& name, std::vector<std::string> argv,
                         const Host* host = nullptr, bool agent = false) {
    // With --security, every process of ours takes its credentials from DIR (on its own host).
    if (!security_.empty()) argv.insert(argv.end(), {"--security", security_});
    if (!plan || !host) {
      argv.insert(argv.end(), {"--log", logs + name + ".log"});
      const std::string out_file = logs + name + ".out";
      children[agent && !exec_agents_ ? fork_process(forked_agent_main, argv, out_file)
                                      : spawn_logged(argv, out_file)] = name;
      return;
    }
    argv[0] = host->bin_dir + "/" + fs::path(argv[0]).filename().string();
    const auto dds = name == "world_server" ? plan->listen_args() : plan->discovery_args();
    argv.insert(argv.end(), dds.begin(), dds.end());
    argv.insert(argv.end(), {"--log", plan->log_arg(*host, logs + name + ".log")});
    children[plan->spawn(*host, argv, logs + name + ".log", logs + name + ".out")] = name;
  };
  const auto start = Clock::now();
  int world_rc = 1;
  try {
    // An ssh world reads a copy of the scenario and writes its run directory there.
    const auto [world_scenario, world_out] =
        plan ? plan->place_world(scenario_) : std::pair<std::string, std::string>{scenario_, out};
    std::vector<std::string> world_args = {(bin / "world_server").string(), world_scenario, "--out",
                                           world_out, "--domain", dom, "--lease", lease};
    if (record_) world_args.push_back("--record");
    if (record_csv_) world_args.push_back("--record-csv");
    if (join_timeout_s_) {
      world_args.insert(world_args.end(), {"--join-timeout", std::to_string(*join_timeout_s_)});
    }
    for (const auto& s : sets) world_args.insert(world_args.end(), {"--set", s});
    start_child("world_server", world_args, plan ? &plan->world_host() : nullptr);
    start_child("comm_bridge", {(bin / "comm_bridge").string(), "--domain", dom, "--lease", lease},
                plan ? &plan->bridge_host() : nullptr);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "launch: %s\n", e.what());
    g_interrupted = 1;
  }
  // Robot K on firmware: its gateway makes a pseudo-terminal (RUN/logs/robot_firmware_K.pty),
  // then the firmware command opens it as its serial line.
  auto start_firmware = [&](const std::string& r, std::vector<std::string> command) {
    const std::string pty = logs + "robot_firmware_" + r + ".pty";
    fs::remove(pty);
    gateway_links["robot_gateway_" + r] = pty;
    start_child("robot_gateway_" + r, {(bin / "robot_gateway").string(), "--id", r, "--domain", dom,
                                       "--lease", lease, "--link", "pty:" + pty});
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (!fs::exists(fs::symlink_status(pty)) && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    command.insert(command.end(), {"--link", "serial:" + pty});
    children[spawn_logged(command, logs + "robot_firmware_" + r + ".out")] = "robot_firmware_" + r;
  };
  const int joining = joining_ >= 0 ? joining_ : kJoiningPerCore * cores;
  std::fprintf(stderr, "launch: %d processes on DDS domain %d; logs in %s\n",
               sc.robots.count + 2 + static_cast<int>(firmware.size()),
               domain, logs.c_str());
  if (plan) std::fprintf(stderr, "%s", plan->describe().c_str());
  int agents_started = 0;
  std::vector<std::string> refused;  // this launch's agents the world refused (exit 3)
  auto start_agents = [&](int joined) {
    while (!g_interrupted && agents_started < sc.robots.count &&
           (joining == 0 || agents_started - joined < joining)) {
      const int k = agents_started++;
      const std::string r = std::to_string(k);
      try {
        if (const auto f = firmware.find(k); f != firmware.end()) {
          start_firmware(r, f->second);
        } else {
          start_child("robot_agent_" + r, {(bin / "robot_agent").string(), "--id", r, "--domain",
                                           dom, "--lease", lease},
                      plan ? &plan->robot_host(k) : nullptr, true);
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "launch: %s\n", e.what());
        g_interrupted = 1;
      }
    }
  };
  start_agents(0);

  // Wait for the world server, showing progress; forward an interrupt to it. A process of the
  // run that fails before the run has started is one the world would wait for until
  // --join-timeout: the launch stops the run at once, saying why (`stopped_by`).
  const bool tty = isatty(2);
  bool world_running = true, forwarded = false, run_started = false;
  std::string stopped_by;
  auto last_progress = Clock::now();
  while (world_running) {
    const pid_t pid = reap(WNOHANG);
    if (pid > 0) {
      const std::string name = children[pid];
      children.erase(pid);
      const int rc = processes[name]["exit_code"].get<int>();
      if (name == "world_server") {
        world_rc = rc;
        world_running = false;
      } else if (rc != 0) {
        std::fprintf(stderr, "%slaunch: %s exited with %d (see %s%s.log)\n", tty ? "\n" : "",
                     name.c_str(), rc, logs.c_str(), name.c_str());
        if (rc == kAgentRefused &&
            (name.rfind("robot_agent_", 0) == 0 || name.rfind("robot_gateway_", 0) == 0)) {
          refused.push_back(name);
        }
        if (!run_started) {
          const nlohmann::json status = read_status(fs::path(out) / "status.json");
          run_started = status.is_object() && status.value("phase", "waiting") != "waiting";
        }
        if (!run_started && stopped_by.empty() && !g_interrupted) {
          stopped_by = name;
          std::fprintf(stderr, "launch: %s failed before the run started: %s\nlaunch: stopping the run\n",
                       name.c_str(), failure_reason(logs, name).c_str());
          g_interrupted = 1;
        }
      }
      continue;
    }
    if (g_interrupted && !forwarded) {
      for (auto& [p, name] : children) {
        if (name == "world_server") kill(p, SIGTERM);
      }
      forwarded = true;
    }
    if (plan) plan->poll_status();
    const bool starting = agents_started < sc.robots.count;
    const bool report = Clock::now() - last_progress > std::chrono::milliseconds(tty ? 200 : 5000);
    if (starting || report) {
      const nlohmann::json status = read_status(fs::path(out) / "status.json");
      if (starting && status.is_object()) start_agents(status.value("robots_joined", 0));
      if (status.is_object() && status.value("phase", "waiting") != "waiting") run_started = true;
      if (report) {
        show_progress(status, tty, start);
        last_progress = Clock::now();
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (tty) std::fprintf(stderr, "\n");

  // Stop everything else this launch started, by pid: agents and bridge leave by themselves
  // when the run finishes; what is still there after a grace period is killed.
  const auto grace = Clock::now() + std::chrono::seconds(3);
  bool termed = false;
  while (!children.empty()) {
    const pid_t pid = reap(WNOHANG);
    if (pid > 0) {
      children.erase(pid);
      continue;
    }
    if (!termed && Clock::now() > grace - std::chrono::seconds(2)) {
      for (auto& [p, name] : children) kill(p, SIGTERM);
      termed = true;
    }
    if (Clock::now() > grace) {
      for (auto& [p, name] : children) kill(p, SIGKILL);
      while (!children.empty()) {
        const pid_t p = reap(0);
        if (p <= 0) break;
        children.erase(p);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (plan) plan->finish();  // a remote world's run directory back; other hosts' /dev/shm
  if (system("fastdds shm clean >/dev/null 2>&1") != 0) {
    // reported at start already
  }
  // What fastdds shm clean does not know: port files of killed processes and the participant
  // lock files of this domain (every process of this launch has exited).
  idl::remove_stale_port_files(domain);
  idl::remove_unheld_lock_files(domain);
  std::ofstream(fs::path(out) / "launch.json") << nlohmann::json{{"processes", processes}}.dump(2)
                                                << "\n";

  for (const auto& n : refused) {
    if (n.rfind("robot_gateway_", 0) == 0) {
      std::fprintf(stderr, "launch: %s refused its firmware or was refused (the reason is in %s%s.log)\n",
                   n.c_str(), logs.c_str(), n.c_str());
    }
  }
  if (!refused.empty()) {
    // Another process drives a robot of this run (started before this launch, or anyone on
    // the domain): the run's summary would look clean, so the launch fails.
    std::string names;
    for (const auto& n : refused) names += (names.empty() ? "" : ", ") + n;
    std::fprintf(stderr,
                 "launch: the world refused this launch's %s (another process on DDS domain %d "
                 "drives those robots; see %s): the run is not this launch's own\n",
                 names.c_str(), domain, logs.c_str());
    return kAgentRefused;
  }
  if (!stopped_by.empty()) {
    std::fprintf(stderr, "launch: stopped: %s failed before the run started (see %s%s.log)\n",
                 stopped_by.c_str(), logs.c_str(), stopped_by.c_str());
    return 1;
  }
  std::ifstream summary_file(fs::path(out) / "summary.json");
  if (world_rc == 0 && summary_file) {
    const nlohmann::json s = nlohmann::json::parse(summary_file);
    std::printf("%s: %d agents, %.0f s simulated in %.2f s wall (%.0f ticks/s)\n", out.c_str(),
                s["robots"].get<int>(), s["sim_time_s"].get<double>(), s["wall_time_s"].get<double>(),
                s["ticks"].get<double>() / std::max(1e-9, s["wall_time_s"].get<double>()));
    std::printf("trajectory_hash %s; results in %s/summary.json\n",
                s["trajectory_hash"].get<std::string>().c_str(), out.c_str());
  } else {
    std::fprintf(stderr, "launch: world server exited with %d; see %sworld_server.log\n", world_rc,
                 logs.c_str());
  }
  return world_rc;
}

}  // namespace swarm
