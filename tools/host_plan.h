#pragma once
// The part of `swarm launch --hosts FILE` that deals with hosts: where each process starts,
// its DDS address options and logs, a remote world's run directory, and the clean-up on each
// host (docs/hosts.md).

#include <sys/types.h>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "hosts.h"

namespace swarm {

/// A launch's processes placed on the hosts of an inventory.
class HostPlan {
 public:
  /// The plan of a launch writing run directory `out` here, on DDS domain `domain`.
  HostPlan(Inventory inventory, std::string out, int domain);
  /// Closes ssh's stdin: what still runs remotely gets SIGTERM.
  ~HostPlan();
  HostPlan(const HostPlan&) = delete;
  HostPlan& operator=(const HostPlan&) = delete;

  /// The host of the world server, of the comm bridge, of robot `k`'s agent.
  const Host& world_host() const { return inventory_.hosts[inventory_.world]; }
  const Host& bridge_host() const { return inventory_.hosts[inventory_.bridge]; }
  const Host& robot_host(int k) const {
    return inventory_.hosts[inventory_.robot_host[static_cast<std::size_t>(k)]];
  }
  /// The world server's address options ({"--listen", A}), and its clients' ({"--discovery", A}).
  std::vector<std::string> listen_args() const;
  std::vector<std::string> discovery_args() const;

  /// Where the world server reads `scenario` and writes its run directory: the launch's own
  /// paths, or on an ssh host a copy of the scenario and a run directory in a directory of this
  /// launch's under the host's work_dir (made now; finish() brings it back). Throws.
  std::pair<std::string, std::string> place_world(const std::string& scenario);
  /// The --log value of a process on `host` whose log is `local_log` here: that path, or for
  /// an ssh host the descriptor that the remote script sends back over ssh's stdout.
  std::string log_arg(const Host& host, const std::string& local_log) const;
  /// Starts `argv` (program first) on `host`; its stdout and stderr go to `out_file`, and for an
  /// ssh host its log (ssh's stdout) to `log_file`. The pid (of ssh, for an ssh host). Throws.
  pid_t spawn(const Host& host, const std::vector<std::string>& argv, const std::string& log_file,
              const std::string& out_file);

  /// Called as the launch waits: keeps `out`/status.json a copy of a remote world's (one copy
  /// at a time, at most one a second); nothing for a world on this machine's file system.
  void poll_status();
  /// Whether `pid` was one of the plan's own helpers (it is then dealt with).
  bool reaped(pid_t pid, int status);
  /// Once every process of the launch has exited: brings a remote world's run directory back
  /// into `out`, removes this launch's directory on its host and cleans what the run left in
  /// /dev/shm on every host not this machine. Problems are printed, never thrown.
  void finish();
  /// One line per host: its name, how it is reached, what runs there.
  std::string describe() const;

 private:
  // Runs shell `script` on `host` and waits for it; stdin from `in_file` ("" none), stdout to
  // `out_file` ("": /dev/null). Its exit code.
  int run_step(const Host& host, const std::string& script, const std::string& in_file,
               const std::string& out_file);

  Inventory inventory_;
  std::string out_;
  int domain_;
  std::string remote_dir_;       // this launch's directory on an ssh world's host ("" otherwise)
  int ssh_stdin_[2] = {-1, -1};  // ssh's stdin: open as long as the launch wants them to run
  pid_t status_fetch_ = 0;
  std::chrono::steady_clock::time_point last_fetch_{};
};

}  // namespace swarm
