#pragma once
// Fast DDS's shared-memory ports as files in /dev/shm, and who holds them. Header-only and free
// of Fast DDS, so `swarm launch` and the tests can use it.
//
// A port P is the segment `fastrtps_portP` (its queue), the named mutex `sem.fastrtps_portP_mutex`
// and, while a process reads it, the lock file `fastrtps_portP_el` that the reader holds with
// flock(). A process opening a port first tests it for a zombie (lock file there but unlocked:
// its reader died) and then re-creates it; the test takes the lock file, and removes it after.
// Fast DDS serialises opens of one port with the named mutex, but breaks and re-creates that
// mutex when locking it times out, and opens then race. With SWARM_DEBUG a restarted world
// showed it: a client of the killed world logged "Port 17438 Zombie. Reset the port" after the
// new discovery server had opened that port, which then heard nobody. Hence
// wait_for_live_listener() for clients and the world server's wait at start.

#include <dirent.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <thread>

namespace swarm::idl {

/// Fast DDS's shared-memory segment file of port `port`.
inline std::string shared_memory_port_file(int port) {
  return "/dev/shm/fastrtps_port" + std::to_string(port);
}

/// Removes the files of shared-memory port `port` (segment, locks, mutex); the number removed.
inline int remove_shared_memory_port(int port) {
  int removed = 0;
  const std::string base = shared_memory_port_file(port);
  for (const std::string& f : {base, base + "_el", base + "_sl",
                               "/dev/shm/sem.fastrtps_port" + std::to_string(port) + "_mutex"}) {
    removed += std::remove(f.c_str()) == 0;
  }
  return removed;
}

/// Who reads port `port`: nobody ever (no lock file), a live process, or one that died.
enum class PortReader { none, alive, dead };

/// A file as /proc/locks names it, in lines like "3: FLOCK  ADVISORY  WRITE 2351 00:19:1234 0
/// EOF": the kernel prints "%02x:%02x:%lu" (device major, minor, inode).
inline std::string proc_locks_file_id(const struct stat& st) {
  char id[64];
  std::snprintf(id, sizeof id, "%02x:%02x:%llu", major(st.st_dev), minor(st.st_dev),
                static_cast<unsigned long long>(st.st_ino));
  return id;
}

/// The holder of port `port`'s lock file, read off /proc/locks: nullopt when the port has no lock
/// file, 0 when no process holds it, else the holder's pid (-1: held, pid unreadable). (Probing the
/// lock by taking it could make a reader that starts at that moment fail to take it.)
inline std::optional<int> port_lock_holder(int port) {
  struct stat st {};
  if (::stat((shared_memory_port_file(port) + "_el").c_str(), &st) != 0) return std::nullopt;
  const std::string file = " " + proc_locks_file_id(st) + " ";
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    const auto at = line.find(file);
    if (at == std::string::npos || line.find("FLOCK") == std::string::npos) continue;
    // "3: FLOCK  ADVISORY  WRITE 2351 00:19:1234 0 EOF": the pid precedes the file.
    const auto start = line.rfind(' ', at - 1);
    const int pid = start == std::string::npos ? 0 : std::atoi(line.c_str() + start + 1);
    return pid > 0 ? pid : -1;
  }
  return 0;
}

/// Port `port`'s reader: whether a process holds its lock file.
inline PortReader port_reader(int port) {
  const std::optional<int> holder = port_lock_holder(port);
  if (!holder) return PortReader::none;
  return *holder != 0 ? PortReader::alive : PortReader::dead;
}

/// The pid of the process that reads port `port` (holds its lock file); 0 when none does.
inline int port_reader_pid(int port) { return std::max(port_lock_holder(port).value_or(0), 0); }

/// Whether a process other than this one maps port `port`'s segment, or a removed copy of it.
inline bool port_mapped_by_others(int port) {
  const std::string file = shared_memory_port_file(port);
  const std::string self = std::to_string(::getpid());
  DIR* proc = ::opendir("/proc");
  if (!proc) return false;
  bool mapped = false;
  while (const dirent* e = ::readdir(proc)) {
    const std::string pid = e->d_name;
    if (pid.find_first_not_of("0123456789") != std::string::npos || pid == self) continue;
    std::ifstream maps("/proc/" + pid + "/maps");
    std::string line;
    while (!mapped && std::getline(maps, line)) {
      const auto at = line.find(file);
      // The path ends the line, or is followed by " (deleted)".
      mapped = at != std::string::npos &&
               (at + file.size() == line.size() || line[at + file.size()] == ' ');
    }
    if (mapped) break;
  }
  ::closedir(proc);
  return mapped;
}

/// Waits until port `port` has a live reader (a client waits so for its discovery server before
/// it opens the server's port). Calls `report` every `report_every` while it waits; false if
/// `stop()` became true first.
inline bool wait_for_live_listener(int port, const std::function<bool()>& stop,
                                   const std::function<void()>& report,
                                   std::chrono::steady_clock::duration report_every) {
  auto next_report = std::chrono::steady_clock::now() + report_every;
  while (port_reader(port) != PortReader::alive) {
    if (stop()) return false;
    if (std::chrono::steady_clock::now() >= next_report) {
      report();
      next_report += report_every;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return true;
}

}  // namespace swarm::idl
