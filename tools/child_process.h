#pragma once
// Starting a child process with its standard streams on files: the one spawner of swarm
// launch (its processes and the commands on other hosts) and swarm experiment (its runs).

#include <sys/types.h>

#include <string>
#include <vector>

namespace swarm {

/// Starts `argv` (argv[0] found on PATH unless it names a path) with the given stdin
/// descriptor (-1: /dev/null) and stdout and stderr files (appended, created 0644 when missing;
/// "" is /dev/null, and an stderr equal to stdout shares its descriptor); returns its pid.
/// Throws std::runtime_error "cannot start ARGV0: why" when it cannot start.
pid_t spawn_process(const std::vector<std::string>& argv, int stdin_fd, const std::string& out,
                    const std::string& err);

/// Remembers main's arguments, so that a child of fork_process() can show its own command line
/// in their place (ps, pgrep -f, /proc/PID/cmdline). Call it first thing in main.
void remember_command_line(int argc, char** argv);

/// Starts `entry(argv)` in a child forked from this process, which must have one thread only
/// (a fork copies just the calling thread): stdin on /dev/null, stdout and stderr appended to
/// `out`, no other descriptor, SIGINT and SIGTERM at their defaults, `argv` as its command line
/// (see remember_command_line) and argv[0]'s file name as its process name; the child exits
/// with what `entry` returns. Against spawn_process() of a program whose code this process
/// holds, the child skips loading and relocating that program's shared libraries (Fast DDS:
/// about 15 ms of CPU per process here; docs/performance.md). Returns the child's pid.
pid_t fork_process(int (*entry)(int, char**), const std::vector<std::string>& argv,
                   const std::string& out);

}  // namespace swarm
