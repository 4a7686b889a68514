#pragma once
// Reading an input file (a scenario, an experiment, a hosts file): only a regular file that
// can be read, of a bounded size. A directory, /dev/null, a FIFO or a terminal is refused by
// name before anything reads from it, so no input can block a command or fill its memory.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <string>

namespace swarm {

/// Largest scenario file read, bytes: 8 MiB (a `poses` placement of the 100 000 robots a
/// scenario may have is about 4 MB).
inline constexpr std::size_t kMaxScenarioFileBytes = std::size_t{8} << 20;
/// Largest experiment file read, bytes: 1 MiB.
inline constexpr std::size_t kMaxExperimentFileBytes = std::size_t{1} << 20;

namespace input_file_detail {
inline std::string kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}
}  // namespace input_file_detail

/// Reads the whole of `path`, a regular file of at most `max_bytes`. On failure returns false
/// and sets `problem` to why, e.g. "is a directory, not a file" or "does not exist"; `text` is
/// then empty.
inline bool read_input_file(const std::string& path, std::size_t max_bytes, std::string& text,
                            std::string& problem) {
  using input_file_detail::kind_of;
  text.clear();
  struct stat st {};
  // Checked before opening: opening a FIFO for reading waits for a writer.
  if (::stat(path.c_str(), &st) != 0) {
    problem =
        errno == ENOENT ? "does not exist" : std::string("cannot be read: ") + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    problem = "is " + kind_of(st.st_mode) + ", not a file";
    return false;
  }
  // O_NONBLOCK: should the path have become a FIFO since, opening it does not wait either.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) {
    problem = std::string("cannot be read: ") + std::strerror(errno);
    return false;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    problem = "is " + kind_of(st.st_mode) + ", not a file";
    return false;
  }
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    problem = "is " + std::to_string(st.st_size) + " bytes, more than the " +
              std::to_string(max_bytes) + " such a file may have";
    return false;
  }
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      problem = std::string("cannot be read: ") + std::strerror(errno);
      text.clear();
      return false;
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > max_bytes) {  // grew while being read
      problem = "is more than the " + std::to_string(max_bytes) + " bytes such a file may have";
      text.clear();
      return false;
    }
  }
  return true;
}

}  // namespace swarm
