#pragma once
// `swarm launch --hosts FILE`: the inventory of hosts a distributed run is spread over, and the
// commands that start a process on each (docs/hosts.md).

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "shell_words.h"  // shell_word, shell_line: the quoting of the commands below

namespace swarm {

/// How `swarm launch` starts a command on a host.
struct HostReach {
  enum class Kind {
    kLocal,   ///< on this machine, as is
    kPrefix,  ///< on this machine, after a command prefix (`ip netns exec NS`, `nsenter ...`)
    kSsh,     ///< over ssh; the host shares no file system with this machine
  };
  Kind kind = Kind::kLocal;         ///< which of the three
  std::vector<std::string> prefix;  ///< kPrefix: the words put before every command
  std::string ssh_target;           ///< kSsh: [user@]host, as ssh takes it
  /// kSsh: the ssh client and its options; the target and the remote command follow.
  std::vector<std::string> ssh_command = {"ssh", "-o", "BatchMode=yes"};
};

/// One host of an inventory.
struct Host {
  std::string name;               ///< unique; names the host in messages
  std::string address;            ///< IPv4 address the other hosts reach it at ("" when not given)
  HostReach reach;                ///< how to start commands there
  std::string bin_dir;            ///< swarmsim's bin directory there (default: this machine's)
  std::string work_dir = "/tmp";  ///< kSsh: where the world's run directory is made there
  std::vector<int> robots;        ///< the robot ids whose agents run there, ascending
  int line = 0;                   ///< 1-based line of its entry in the inventory
};

/// A parsed and checked inventory: every robot on exactly one host.
struct Inventory {
  std::string file;                     ///< where it was read from
  std::vector<Host> hosts;              ///< in file order
  std::size_t world = 0;                ///< index of the host that runs the world server
  std::size_t bridge = 0;               ///< index of the host that runs the comm bridge
  std::vector<std::size_t> robot_host;  ///< robot id -> index of its host
};

/// Every problem found in an inventory, each as `file:line: key.path: message`.
class InventoryError : public std::runtime_error {
 public:
  /// Builds the error from its problem lines.
  explicit InventoryError(std::vector<std::string> problems);
  /// The problems, in file order.
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

/// Reads inventory text for a run of `robots` robots; `name` is used in messages and
/// `local_bin` is every host's default bin directory. Throws InventoryError with every problem.
Inventory parse_inventory(const std::string& yaml_text, const std::string& name, int robots,
                          const std::string& local_bin);
/// parse_inventory on the contents of file `path`.
Inventory load_inventory(const std::string& path, int robots, const std::string& local_bin);

/// Robot ids from a list such as "0-4,7" (ranges inclusive); throws std::invalid_argument.
std::vector<int> parse_robot_list(const std::string& text);

/// The remote shell script that runs `argv` under ssh: the process's spdlog log (its
/// `--log /dev/fd/3`) goes to ssh's stdout and its own stdout and stderr to ssh's stderr;
/// when ssh's stdin reaches its end (the launch closed it, exited or was killed, or the ssh
/// client died) the process gets SIGTERM; the script exits with the process's exit code.
std::string remote_script(const std::vector<std::string>& argv);

/// The local command line that runs `argv` (program first) on `host`: `argv` itself, the
/// prefix and `argv`, or ssh with remote_script(argv) run by `sh -c` there. For ssh, the
/// program's stdout is the process's log and its stderr the process's output, and its stdin
/// must stay open as long as the process is to run.
std::vector<std::string> command_on(const Host& host, const std::vector<std::string>& argv);

/// The local command line that runs shell `script` once on `host` (sh -c, through the prefix
/// or ssh), for the steps around a run: copies, clean-ups.
std::vector<std::string> shell_on(const Host& host, const std::string& script);

}  // namespace swarm
