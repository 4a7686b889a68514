#pragma once
// Running build/bin/swarm as a child whose address space is bounded (RLIMIT_AS): an input that
// would take the machine's memory makes it fail (std::bad_alloc, exit 1) instead of swapping,
// and a guard (SIGALRM) ends a child that blocks, so the test fails instead of hanging.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <csignal>
#include <cstddef>
#include <string>
#include <vector>

#include "cli.h"

namespace swarm_test {

/// Runs `swarm ARGS` (no shell) with at most `max_bytes` of address space; after `guard_s`
/// seconds of wall time it is killed (SIGALRM). Exit code, or 128 + the signal that killed it,
/// and its combined stdout and stderr.
inline Result swarm_limited(const std::vector<std::string>& args, std::size_t max_bytes,
                            unsigned guard_s = 120) {
  std::vector<std::string> argv = {std::string(SWARM_BIN_DIR) + "/swarm"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargs;
  for (auto& a : argv) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const rlimit limit{max_bytes, max_bytes};
    setrlimit(RLIMIT_AS, &limit);
    signal(SIGALRM, SIG_DFL);
    alarm(guard_s);  // kept across exec: the default action ends the process
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    execv(cargs[0], cargs.data());
    _exit(127);
  }
  close(fds[1]);
  Result r;
  char buf[65536];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    r.output.append(buf, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

}  // namespace swarm_test
