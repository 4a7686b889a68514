// A distributed run across two hosts: two network namespaces of our own (tests/support/
// two_hosts.h) stand for the world's host and the agents' host. The processes then talk over
// UDP (they share no loopback), with reliable streams. The link delays every packet by 2 ms and
// drops 1 % of them (tc netem, or a user-space relay where the kernel has no netem). Needs root
// (to make namespaces); without it the test is reported skipped (exit code 77), not passed.
#include <catch2/catch.hpp>
#include <string>

#include "support/processes.h"
#include "support/two_hosts.h"

using namespace swarm_test;

TEST_CASE("a run across two hosts (network namespaces, over UDP) is the same run as in process",
          "[distributed][multihost]") {
  TwoHosts::skip_unless_possible();
  TwoHosts hosts(2, 1);  // 2 ms delay, 1 % loss, each way
  hosts.skip_unless_ok();
  if (hosts.relayed()) WARN("no netem in this kernel: the link is a user-space relay (TUN devices)");
  Processes p(39);
  const std::string sc = p.write("two_hosts.yaml", small_scenario(4, 10.0));
  // The world (also the discovery server) and the bridge on host a, the agents on host b.
  const std::string world = TwoHosts::address("a");
  p.run_under(hosts.on("a"));
  p.start_world(sc, {"--listen", world});
  p.start_bridge({"--discovery", world});
  p.run_under(hosts.on("b"));
  for (int r = 0; r < 4; ++r) p.start_agent(r, {"--discovery", world});
  const int rc = p.wait_world();
  INFO("world log:\n" << slurp(p.dir() / "world.log") << "\nagent 0 log:\n"
                      << slurp(p.dir() / "agent0-1.log"));
  REQUIRE(rc == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 100);
  // Lost packets (with netem) were repaired by the reliable streams, not stepped over.
  CHECK(s["missed_commands"] == 0);
  CHECK(s["ticks_without_deliveries"] == 0);
  CHECK(s["robots_lost"].empty());
  // The frames went over the link, not through shared memory: host b received 467 kB in this
  // run as written (400 frames and the rest), a run's discovery traffic alone is far less.
  CHECK(hosts.received_by_b() > 100 * 1000);
  CHECK(s["trajectory_hash"] == read_json(p.run_in_process(sc) / "summary.json")["trajectory_hash"]);
}

TEST_CASE(
    "a secured run across two hosts (network namespaces, over UDP) is the same run as in "
    "process",
    "[distributed][multihost][security]") {
  TwoHosts::skip_unless_possible();
  TwoHosts hosts(2, 1);  // 2 ms delay, 1 % loss, each way
  hosts.skip_unless_ok();
  Processes p(51);
  const std::string sc = p.write("two_hosts.yaml", small_scenario(4, 10.0));
  const std::string creds = (p.dir() / "credentials").string();
  REQUIRE(std::system((std::string(SWARM_SOURCE_DIR) + "/deploy/make_security.sh " + creds +
                       " 4 >/dev/null")
                          .c_str()) == 0);
  // Secured processes have no discovery server: they announce themselves to the world's
  // participant at the address the world listens on.
  const std::string world = TwoHosts::address("a");
  p.run_under(hosts.on("a"));
  p.start_world(sc, {"--listen", world, "--security", creds});
  p.start_bridge({"--discovery", world, "--security", creds});
  p.run_under(hosts.on("b"));
  for (int r = 0; r < 4; ++r) p.start_agent(r, {"--discovery", world, "--security", creds});
  const int rc = p.wait_world();
  INFO("world log:\n"
       << slurp(p.dir() / "world.log") << "\nagent 0 log:\n"
       << slurp(p.dir() / "agent0-1.log"));
  REQUIRE(rc == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 100);
  CHECK(s["missed_commands"] == 0);
  CHECK(s["robots_lost"].empty());
  CHECK(hosts.received_by_b() > 100 * 1000);  // the frames went over the link
  CHECK(s["trajectory_hash"] ==
        read_json(p.run_in_process(sc) / "summary.json")["trajectory_hash"]);
}
