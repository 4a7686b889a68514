#pragma once
// Which RTPS participant id (and so which ports) each process of a run takes, and the files on
// this host that claim them. Header-only and free of Fast DDS, so `swarm launch` can clean up.

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <string>

namespace swarm::idl {

/// RTPS participant ids (they fix each process's ports): the world's discovery server, the
/// bridge, the world's endpoints, then agent k at kFirstAgentParticipantId + k.
inline constexpr int kDiscoveryParticipantId = 0;
inline constexpr int kBridgeParticipantId = 1;
inline constexpr int kWorldParticipantId = 2;
inline constexpr int kFirstAgentParticipantId = 3;
/// The highest id whose ports stay inside the domain's port range.
inline constexpr int kMaxParticipantId = 493;

/// RTPS ports: kPortBase + kDomainPortGain * domain + 10 + 2 * id (+1 for user data).
inline constexpr int kPortBase = 7400;
inline constexpr int kDomainPortGain = 1000;

/// Metatraffic unicast port of participant `id` (its user-data port is one more).
inline int metatraffic_port(int domain_id, int id) {
  return kPortBase + kDomainPortGain * domain_id + 10 + 2 * id;
}

/// Fast DDS's shared-memory port file of `port` (its lock and mutex files add suffixes).
inline std::string shared_memory_port_file(int port) {
  return "/dev/shm/fastrtps_port" + std::to_string(port);
}

/// The lock file by which a process claims participant `id` of `domain_id` on this host.
inline std::string participant_lock_path(int domain_id, int id) {
  return "/dev/shm/swarmsim_domain" + std::to_string(domain_id) + "_participant" +
         std::to_string(id) + ".lock";
}

/// Locks `id` for this process (the kernel drops it when the process dies): the open file, or
/// -1 if another live process holds it. Without a lock directory: -2 (nothing to go by).
inline int lock_participant_id(int domain_id, int id) {
  const int fd = ::open(participant_lock_path(domain_id, id).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) return -2;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// Removes the Fast DDS shared-memory port files that dead processes of `domain_id` left behind
/// (those of ids no live process holds); `fastdds shm clean` leaves port files without a lock
/// file of their own. For the start of a run only: while one runs, a killed agent's files
/// mark its ports as ones its peers may still hold open. Returns the number of files removed.
inline int remove_stale_port_files(int domain_id) {
  int removed = 0;
  for (int id = 0; id <= kMaxParticipantId; ++id) {
    const int fd = lock_participant_id(domain_id, id);
    if (fd == -1) continue;  // a live process owns this id
    const int port = metatraffic_port(domain_id, id);
    for (const int p : {port, port + 1}) {
      const std::string base = shared_memory_port_file(p);
      for (const std::string& f : {base, base + "_el", base + "_sl", "/dev/shm/sem.fastrtps_port" +
                                                                          std::to_string(p) + "_mutex"}) {
        removed += std::remove(f.c_str()) == 0;
      }
    }
    if (fd >= 0) ::close(fd);
  }
  return removed;
}

}  // namespace swarm::idl
