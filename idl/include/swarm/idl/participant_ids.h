#pragma once
// Which RTPS participant id (and so which ports) each process of a run takes, and the files on
// this host that claim them. Header-only and free of Fast DDS, so `swarm launch` can clean up.

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "swarm/idl/shared_memory_ports.h"

namespace swarm::idl {

/// RTPS participant ids (they fix each process's ports): the world's discovery server, the
/// bridge, the world's endpoints, then agent k at kFirstAgentParticipantId + k.
inline constexpr int kDiscoveryParticipantId = 0;
inline constexpr int kBridgeParticipantId = 1;
inline constexpr int kWorldParticipantId = 2;
inline constexpr int kFirstAgentParticipantId = 3;
/// The highest id whose ports stay inside the domain's port range.
inline constexpr int kMaxParticipantId = 493;

/// The world's discovery server listens on kDiscoveryPortBase + domain unless told otherwise.
inline constexpr int kDiscoveryPortBase = 17400;

/// RTPS ports: kPortBase + kDomainPortGain * domain + 10 + 2 * id (+1 for user data).
inline constexpr int kPortBase = 7400;
inline constexpr int kDomainPortGain = 1000;

/// The highest DDS domain id whose ports (up to the user-data port of kMaxParticipantId) stay
/// below 65536.
inline constexpr int kMaxDomainId = 57;

/// Metatraffic unicast port of participant `id` (its user-data port is one more).
inline int metatraffic_port(int domain_id, int id) {
  return kPortBase + kDomainPortGain * domain_id + 10 + 2 * id;
}

/// The lock file by which a process claims participant `id` of `domain_id` on this host.
inline std::string participant_lock_path(int domain_id, int id) {
  return "/dev/shm/swarmsim_domain" + std::to_string(domain_id) + "_participant" +
         std::to_string(id) + ".lock";
}

/// The lock file by which the clients of `domain_id` on this host take turns to connect.
inline std::string connect_lock_path(int domain_id) {
  return "/dev/shm/swarmsim_domain" + std::to_string(domain_id) + "_connect.lock";
}

/// Opens `path` (creating it) and locks it for this process with flock() (the kernel drops the
/// lock when the process dies), waiting for it if `wait`: the open file, to close to unlock;
/// -1 if the lock was not taken; -2 if the file cannot be opened (nothing to go by).
inline int lock_file(const std::string& path, bool wait) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) return -2;
  if (::flock(fd, wait ? LOCK_EX : LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// Locks `id` for this process: the open file, or -1 if another live process holds it. Without
/// a lock directory: -2 (nothing to go by).
inline int lock_participant_id(int domain_id, int id) {
  return lock_file(participant_lock_path(domain_id, id), false);
}

/// Removes the Fast DDS shared-memory port files that dead processes of `domain_id` left behind
/// (those of ids no live process holds, and the discovery server's port `discovery_port` if its
/// server died, or if no process reads or maps it; 0: the default port); `fastdds shm clean`
/// leaves port files without a lock file of their own. For the start of a run (or of a restarted
/// world) and its end, once its processes are gone: while a run goes on, a killed agent's files
/// mark its ports as ones its peers may still hold open. Returns the number of files removed.
inline int remove_stale_port_files(int domain_id, int discovery_port = 0) {
  int removed = 0;
  for (int id = 0; id <= kMaxParticipantId; ++id) {
    const int fd = lock_participant_id(domain_id, id);
    if (fd == -1) continue;  // a live process owns this id
    const int port = metatraffic_port(domain_id, id);
    removed += remove_shared_memory_port(port) + remove_shared_memory_port(port + 1);
    if (fd >= 0) ::close(fd);
  }
  // A killed discovery server's port still has the dead reader registered: its queue fills and
  // a new server reusing it is never heard. The killed world's clients may have re-created the
  // port (to write to it), so it is removed only if its reader is known dead.
  const int port = discovery_port > 0 ? discovery_port : kDiscoveryPortBase + domain_id;
  const PortReader reader = port_reader(port);
  // A port whose reader closed it (no lock file) while a killed client still counted as one of
  // its users: Fast DDS removes a port's files when its last user closes it, which a killed
  // process never does, and the port has no lock file for `fastdds shm clean` to find. Its
  // files are left over once no process maps it (a live client maps it until it lets go).
  if (reader == PortReader::dead ||
      (reader == PortReader::none && ::access(shared_memory_port_file(port).c_str(), F_OK) == 0 &&
       !port_mapped_by_others(port))) {
    removed += remove_shared_memory_port(port);
  }
  return removed;
}

/// Removes `domain_id`'s participant and connect lock files that no live process holds (the
/// claims of finished runs, ~500 files a domain, which `fastdds shm clean` does not know).
/// For the end of a run, once none of its processes lives: a process that opened a lock file
/// but had not locked it yet would lock a removed file. Returns the number removed.
inline int remove_unheld_lock_files(int domain_id) {
  int removed = 0;
  std::vector<std::string> paths = {connect_lock_path(domain_id)};
  for (int id = 0; id <= kMaxParticipantId; ++id) paths.push_back(participant_lock_path(domain_id, id));
  for (const std::string& path : paths) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) continue;  // not there
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) removed += ::unlink(path.c_str()) == 0;
    ::close(fd);
  }
  return removed;
}

}  // namespace swarm::idl
