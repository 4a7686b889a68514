// world_server with the test-only controller and measure of beacon_plugin.h: the real world
// server, one more controller and measure registered.
#include "beacon_plugin.h"
#include "swarm/server/world_server_shell.h"

int main(int argc, char** argv) {
  return swarm_test::kBeaconRegistered ? swarm::run_world_server(argc, argv) : 1;
}
