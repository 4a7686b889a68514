// robot_agent: one robot's controller as its own process (see robot_agent_shell.cpp).
#include "swarm/agent/robot_agent_shell.h"

int main(int argc, char** argv) { return swarm::run_robot_agent(argc, argv); }
