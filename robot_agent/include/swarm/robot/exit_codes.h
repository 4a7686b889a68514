#pragma once
// The exit codes of every swarmsim executable (swarm, world_server, comm_bridge, robot_agent,
// robot_gateway, robot_firmware), one table: README.md, "Exit codes". The same failure gives
// the same code whatever the command.

#include <stdexcept>
#include <string>

namespace swarm {

/// Done: the run finished, the file was written, the plan printed.
inline constexpr int kExitOk = 0;
/// Something failed while running: a run of an experiment, a file that could not be written,
/// a process of a launch, an incomplete merge.
inline constexpr int kExitFailed = 1;
/// Refused input, before anything ran or was written: a bad command line (unknown command or
/// option, a value out of its range), a bad scenario, experiment, hosts or recording file.
inline constexpr int kExitBadInput = 2;
/// A process of a distributed run refused the configuration (an agent's or firmware's, either
/// side saying why), or a world whose agents did not join.
inline constexpr int kExitRefused = 3;
/// A client gave up: no world heard for --give-up-after, a firmware's gateway gone.
inline constexpr int kExitGaveUp = 4;
/// Stopped by Ctrl-C (SIGINT) or SIGTERM before the end (128 + SIGINT, as a shell reports it).
inline constexpr int kExitInterrupted = 130;

/// Input refused by name: a command-line value or an input file. Commands exit kExitBadInput
/// with its message.
class BadInput : public std::runtime_error {
 public:
  explicit BadInput(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace swarm
