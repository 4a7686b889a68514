#pragma once
// `swarm launch`: a distributed run on this machine, one process per robot.

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

namespace swarm {

/// Registers `swarm launch` on `app`; run() executes it when it was chosen.
class LaunchCommand {
 public:
  /// Adds the subcommand and its options to `app`.
  void add_to(CLI::App& app);
  /// The exit code when `launch` was parsed (the world server's), else nothing.
  std::optional<int> run();

 private:
  CLI::App* command_ = nullptr;
  std::string scenario_;
  std::vector<std::string> sets_;
  std::optional<std::uint64_t> seed_;
  std::string out_;
  int domain_ = -1;
  double join_timeout_s_ = 60.0;
  double lease_s_ = 2.0;
};

}  // namespace swarm
