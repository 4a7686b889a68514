#pragma once
// `swarm launch`: a distributed run on this machine, one process per robot.

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "swarm/robot/exit_codes.h"

namespace swarm {

/// Registers `swarm launch` on `app`; run() executes it when it was chosen.
class LaunchCommand {
 public:
  /// Agents are started as a stream, at most this many per core started and not yet joined:
  /// 320 agents started at once on 2 cores starved the world server, which dropped them by
  /// lease, and none joined (docs/performance.md, "Past 100 agents").
  static constexpr int kJoiningPerCore = 32;
  /// Exit code of an agent the world refused, and of a launch one of whose agents was refused.
  static constexpr int kAgentRefused = kExitRefused;

  /// Adds the subcommand and its options to `app`.
  void add_to(CLI::App& app);
  /// The exit code when `launch` was parsed (the world server's), else nothing.
  std::optional<int> run();

 private:
  CLI::App* command_ = nullptr;
  std::string scenario_;
  std::vector<std::string> sets_;
  std::optional<std::uint64_t> seed_;
  std::optional<double> duration_s_;
  bool record_ = false;      // recording.mcap
  bool record_csv_ = false;  // the CSV recording
  std::optional<int> threads_;  // swarm run's option: refused, with why
  std::string out_;
  int domain_ = -1;
  std::optional<double> join_timeout_s_;  // unset: the world server's default
  double lease_s_ = 2.0;
  int joining_ = -1;  // agents started and not yet joined at once; -1: kJoiningPerCore per core
  std::vector<std::string> firmware_;  // K=COMMAND: robot K on a gateway and that firmware
  std::string hosts_;  // --hosts FILE: the inventory the run is spread over (docs/hosts.md)
  std::string security_;  // DDS Security credentials (deploy/make_security.sh); empty: none
  bool exec_agents_ = false;  // agents as programs of their own, not forked from launch
};

}  // namespace swarm
