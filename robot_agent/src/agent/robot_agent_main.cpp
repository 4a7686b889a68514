// robot_agent: one robot's controller as its own process (see robot_agent_shell.cpp).
// `swarm launch` forks its agents straight into run_robot_agent, without this main
// (tools/launch.cpp, --exec-agents runs this program): keep main to this one call.
#include "swarm/agent/robot_agent_shell.h"

int main(int argc, char** argv) { return swarm::run_robot_agent(argc, argv); }
