#include "child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>  // errno, program_invocation_name (GNU)
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

extern char** environ;

namespace swarm {
namespace {

// How both spawners open a child's stdout and stderr: appended, created 0644; "" is /dev/null.
constexpr int kOutputFlags = O_WRONLY | O_CREAT | O_APPEND;
constexpr mode_t kOutputMode = 0644;
const char* output_path(const std::string& file) {
  return file.empty() ? "/dev/null" : file.c_str();
}

}  // namespace

pid_t spawn_process(const std::vector<std::string>& argv, int stdin_fd, const std::string& out,
                    const std::string& err) {
  std::vector<char*> cargs;
  for (const auto& a : argv) cargs.push_back(const_cast<char*>(a.c_str()));
  cargs.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (stdin_fd >= 0) {
    posix_spawn_file_actions_adddup2(&actions, stdin_fd, 0);
  } else {
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  }
  posix_spawn_file_actions_addopen(&actions, 1, output_path(out), kOutputFlags, kOutputMode);
  if (err == out) {
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
  } else {
    posix_spawn_file_actions_addopen(&actions, 2, output_path(err), kOutputFlags, kOutputMode);
  }
  pid_t pid = 0;
  // spawnp: a firmware, prefix or ssh command may name a program on PATH (qemu-arm, ssh ...).
  const int rc = posix_spawnp(&pid, cargs[0], &actions, nullptr, cargs.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  return pid;
}

namespace {

// The memory the kernel shows as this process's command line: main's argument strings and,
// right after them, the environment's (as setproctitle(3) takes it). Empty until remembered.
char* g_title_begin = nullptr;
char* g_title_end = nullptr;

// In a forked child: `argv`, joined by spaces, in place of the remembered command line. The
// environment's strings move to the heap first, since they are overwritten.
void set_command_line(const std::vector<std::string>& argv) {
  const std::string name = std::filesystem::path(argv.at(0)).filename().string();
  prctl(PR_SET_NAME, name.substr(0, 15).c_str());
  // glibc's names of the program (in its messages) point into the memory overwritten below.
  program_invocation_name = strdup(argv[0].c_str());
  program_invocation_short_name = strdup(name.c_str());
  if (!g_title_begin) return;
  std::size_t count = 0;
  while (environ[count]) ++count;
  char** moved = new char*[count + 1];
  for (std::size_t i = 0; i < count; ++i) moved[i] = strdup(environ[i]);
  moved[count] = nullptr;
  environ = moved;
  std::string title;
  for (const auto& a : argv) title += (title.empty() ? "" : " ") + a;
  const std::size_t room = static_cast<std::size_t>(g_title_end - g_title_begin);
  const std::size_t n = std::min(title.size(), room - 1);
  std::memcpy(g_title_begin, title.data(), n);
  std::memset(g_title_begin + n, 0, room - n);
}

// This process's thread count, from /proc (0 if unknown).
int thread_count() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  int threads = 0;
  while (std::fgets(line, sizeof line, f)) {
    if (std::sscanf(line, "Threads: %d", &threads) == 1) break;
  }
  std::fclose(f);
  return threads;
}

}  // namespace

void remember_command_line(int argc, char** argv) {
  if (argc < 1) return;
  char* end = argv[argc - 1] + std::strlen(argv[argc - 1]) + 1;
  for (int i = 0; i < argc; ++i) {
    if (argv[i] > end || argv[i] < argv[0]) return;  // not the kernel's layout: leave it
  }
  for (char** e = environ; *e && *e == end; ++e) end += std::strlen(*e) + 1;
  g_title_begin = argv[0];
  g_title_end = end;
}

pid_t fork_process(int (*entry)(int, char**), const std::vector<std::string>& argv,
                   const std::string& out) {
  // A child forked beside other threads could find a lock held for ever by one that it lacks.
  if (thread_count() > 1) {
    throw std::logic_error("cannot fork " + argv.at(0) + ": this process has other threads");
  }
  std::fflush(nullptr);  // or the child writes this process's buffered output again
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start " + argv.at(0) + ": " + std::strerror(errno));
  if (pid > 0) return pid;
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  const int in = open("/dev/null", O_RDONLY);
  const int log = open(output_path(out), kOutputFlags, kOutputMode);
  if (in < 0 || log < 0 || dup2(in, 0) < 0 || dup2(log, 1) < 0 || dup2(log, 2) < 0) _exit(127);
  close_range(3, ~0U, 0);
  set_command_line(argv);
  std::vector<std::string> args = argv;  // entry may modify its arguments, as main may
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  const int rc = entry(static_cast<int>(args.size()), cargs.data());
  std::fflush(nullptr);
  _exit(rc);
}

}  // namespace swarm
