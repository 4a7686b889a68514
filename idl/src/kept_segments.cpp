#include "swarm/idl/kept_segments.h"

#include "swarm/idl/shared_memory_ports.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>

namespace swarm::idl {

namespace {

// Lock files this process holds for the segments it put back: open (and so locked) until the
// process exits, when the kernel drops the locks.
std::mutex g_held_mutex;
std::vector<int> g_held;
std::atomic<int> g_restored{0};

std::string kept_name(const std::string& name) { return "swarmsim_kept_" + name; }

// The files this process holds a flock() on, as /proc/locks names them (proc_locks_file_id).
std::set<std::string> own_flocked_files() {
  std::set<std::string> files;
  std::ifstream locks("/proc/locks");
  std::string line;
  const std::string pid = std::to_string(::getpid());
  while (std::getline(locks, line)) {
    // "3: FLOCK  ADVISORY  WRITE 2351 00:19:1234 0 EOF" ("3: -> FLOCK ..." for a waiter).
    std::istringstream in(line);
    std::string word, kind, owner, file;
    in >> word >> kind;
    if (kind == "->") in >> kind;
    if (kind != "FLOCK") continue;
    in >> word >> word >> owner >> file;
    if (owner == pid) files.insert(file);
  }
  return files;
}

}  // namespace

std::vector<std::string> own_shared_memory_segments(const std::string& shm_dir) {
  std::vector<std::string> segments;
  const std::set<std::string> locked = own_flocked_files();
  if (locked.empty()) return segments;
  static const std::regex lock_file("fastrtps_[0-9a-f]{16}_el");
  DIR* dir = ::opendir(shm_dir.c_str());
  if (!dir) return segments;
  while (const dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    if (!std::regex_match(name, lock_file)) continue;
    struct stat st {};
    if (::stat((shm_dir + "/" + name).c_str(), &st) != 0) continue;
    if (locked.count(proc_locks_file_id(st))) segments.push_back(name.substr(0, name.size() - 3));
  }
  ::closedir(dir);
  return segments;
}

int remove_stale_kept_segments(const std::string& shm_dir) {
  static const std::regex kept("swarmsim_kept_(fastrtps_[0-9a-f]{16})(_el)?");
  std::set<std::string> segments;
  DIR* dir = ::opendir(shm_dir.c_str());
  if (!dir) return 0;
  while (const dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    std::smatch m;
    if (std::regex_match(name, m, kept)) segments.insert(m[1]);
  }
  ::closedir(dir);
  // Stale unless the segment's lock file (the kept link of it, or the original) is locked:
  // by its participant, or by the process keeping it.
  auto held = [&](const std::string& lock) {
    const int fd = ::open((shm_dir + "/" + lock).c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    const bool locked = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
    ::close(fd);
    return locked;
  };
  int removed = 0;
  for (const std::string& s : segments) {
    if (held(kept_name(s + "_el")) || held(s + "_el")) continue;
    for (const std::string& f : {kept_name(s), kept_name(s + "_el")}) {
      removed += ::unlink((shm_dir + "/" + f).c_str()) == 0;
    }
  }
  return removed;
}

SegmentKeeper::SegmentKeeper(std::vector<std::string> segments, std::string shm_dir)
    : segments_(std::move(segments)), dir_(std::move(shm_dir)) {
  for (const std::string& s : segments_) {
    for (const std::string& f : {s, s + "_el"}) {
      const std::string path = dir_ + "/" + f, keep = dir_ + "/" + kept_name(f);
      ::unlink(keep.c_str());
      (void)::link(path.c_str(), keep.c_str());
    }
  }
}

SegmentKeeper::~SegmentKeeper() {
  for (const std::string& s : segments_) {
    const std::string segment = dir_ + "/" + s, lock = segment + "_el";
    const std::string kept_segment = dir_ + "/" + kept_name(s), kept_lock = dir_ + "/" + kept_name(s + "_el");
    if (::access(segment.c_str(), F_OK) == 0 || ::access(kept_segment.c_str(), F_OK) != 0) {
      ::unlink(kept_segment.c_str());  // still there (or never kept): nothing to put back
      ::unlink(kept_lock.c_str());
      continue;
    }
    ::rename(kept_segment.c_str(), segment.c_str());
    if (::rename(kept_lock.c_str(), lock.c_str()) != 0) {
      // No lock file kept: a new one, so that `fastdds shm clean` still finds the segment.
      const int fd = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
      if (fd >= 0) ::close(fd);
    }
    const int fd = ::open(lock.c_str(), O_RDWR | O_CLOEXEC);
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) == 0) {
      std::lock_guard<std::mutex> held(g_held_mutex);
      g_held.push_back(fd);
    } else if (fd >= 0) {
      ::close(fd);
    }
    ++g_restored;
  }
}

int SegmentKeeper::restored() { return g_restored.load(); }

}  // namespace swarm::idl
