#pragma once
// Identities of one process's session (a world's run, an agent's join, a firmware's link): drawn
// fresh at each start, never from a run's seeded streams, so two sessions never share one.

#include <unistd.h>

#include <cstdint>
#include <random>

namespace swarm {

/// A new 64-bit session id: two draws of the system's random device, mixed with the pid.
inline std::uint64_t new_session_id() {
  std::random_device rd;
  return (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ static_cast<std::uint64_t>(getpid());
}

}  // namespace swarm
