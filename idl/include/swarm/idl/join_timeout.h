#pragma once
// How long the world server waits for every agent to join (header-only, free of Fast DDS: the
// world server and `swarm launch` share it).

#include <algorithm>

namespace swarm::idl {

/// The wait unless --join-timeout says otherwise: 60 s, or half a second per agent for large
/// swarms (320 agents took 75 s to join on 2 cores).
inline double default_join_timeout_s(int robots) { return std::max(60.0, 0.5 * robots); }

/// Help text of --join-timeout.
constexpr const char* kJoinTimeoutHelp =
    "Seconds to wait for every agent (default 60, or 0.5 per agent if more)";

}  // namespace swarm::idl
