// A controller and a measure registered from a test (tests/support/beacon_plugin.h) run in
// process and distributed with no change to core files, and give the same results.
#include <catch2/catch.hpp>

#include "beacon_plugin.h"
#include "processes.h"
#include "swarm/scenario/scenario.h"
#include "swarm/run/simulation.h"

using namespace swarm_test;

namespace {

const std::string kBeaconScenario = small_scenario(4, 8.0,
                                                   "controller: {name: test_beacon, params: "
                                                   "{turn_every: 15}}\n");

}  // namespace

TEST_CASE("a test's own controller and measure are checked like the built-in ones",
          "[plugins]") {
  REQUIRE(kBeaconRegistered);
  const swarm::Scenario sc = swarm::parse_scenario(kBeaconScenario, "beacon");
  CHECK(sc.measures == std::vector<std::string>{"test_beacon_counts"});
  CHECK(sc.controller.params.at("speed_mps") == 0.2);
  CHECK_THROWS_AS(swarm::parse_scenario(kBeaconScenario, "beacon", {"controller.params.speed_mps=1"}),
                  swarm::ScenarioError);
  // The measure needs the "heard" number, which random_walk does not report.
  CHECK_THROWS_WITH(swarm::parse_scenario(small_scenario(2, 1.0, "measures: [test_beacon_counts]\n"),
                                          "rw"),
                    Catch::Contains("does not report: heard"));
}

TEST_CASE("a controller and a measure registered from a test run in process and distributed "
          "with the same results",
          "[plugins][distributed][parity]") {
  REQUIRE(kBeaconRegistered);
  Processes p(41);
  const std::string file = p.write("beacon.yaml", kBeaconScenario);
  // In process: this test process has them registered.
  swarm::RunOptions options;
  options.out_dir = (p.dir() / "in_process").string();
  const nlohmann::json a = swarm::run_in_process(swarm::load_scenario(file), options);
  CHECK(a["measures"] == nlohmann::json::array({"motion", "messages", "items", "test_beacon_counts"}));
  CHECK(a["beacon_heard_total"].get<int>() > 0);
  // All four robots turn at the same ticks: the final state is one of the declared two.
  CHECK((a["states_final"] == nlohmann::json{{"forward", 4}} ||
         a["states_final"] == nlohmann::json{{"turning", 4}}));
  CHECK(fs::exists(p.dir() / "in_process" / "beacon.csv"));
  CHECK(slurp(p.dir() / "in_process" / "timeseries.csv").find(",beacon_heard\n") !=
        std::string::npos);

  // The stock world server does not know the controller: the scenario is refused (exit 2).
  const pid_t stock = p.start_world(file, {}, "stock");
  CHECK(p.wait(stock, 30) == 2);

  // Distributed: a world server and agents built with the same registration.
  p.use_executables(bin("plugin_world_server"), bin("plugin_robot_agent"));
  p.start_world(file);
  p.start_bridge();
  for (int r = 0; r < 4; ++r) p.start_agent(r);
  REQUIRE(p.wait_world(120) == 0);
  const nlohmann::json b = p.summary();
  CHECK(b["trajectory_hash"] == a["trajectory_hash"]);
  CHECK(b["missed_commands"] == 0);
  for (const char* key : {"beacon_heard_total", "beacon_turning_final", "states_final",
                          "messages_delivered", "measures", "ticks"}) {
    INFO(key);
    CHECK(b[key] == a[key]);
  }
  CHECK(slurp(p.dir() / "run" / "timeseries.csv") ==
        slurp(p.dir() / "in_process" / "timeseries.csv"));
  CHECK(slurp(p.dir() / "run" / "beacon.csv") == slurp(p.dir() / "in_process" / "beacon.csv"));
}
