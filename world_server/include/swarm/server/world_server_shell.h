#pragma once
// The world server executable as a function, so that a world built with measures and
// controllers of its own (registered before the call) is the same world server.

namespace swarm {

/// Parses the world_server command line and runs the world until the run ends; the exit code.
int run_world_server(int argc, char** argv);

}  // namespace swarm
