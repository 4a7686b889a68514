// world_server: the DDS shell around the world core (see world_server_shell.cpp).
#include "swarm/server/world_server_shell.h"

int main(int argc, char** argv) { return swarm::run_world_server(argc, argv); }
