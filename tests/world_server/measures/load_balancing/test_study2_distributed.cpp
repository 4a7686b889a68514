// Study 2 distributed: the nss_foraging controller in robot_agent processes, the world server and
// the comm bridge over Fast DDS (DDS domain 43, used by no other test) give swarm run's result.
#include <catch2/catch.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "support/processes.h"

using namespace swarm_test;

TEST_CASE("in-process and distributed runs of a small study 2 scenario give the same hash",
          "[distributed][parity][study2]") {
  Processes p(43);
  const std::string scenario = std::string(SWARM_SOURCE_DIR) + "/scenarios/study2/two_sources.yaml";
  // 8 robots, 60 s, sources 2 m away so that discoveries, recruitment and items happen.
  const std::string options =
      "--duration 60 --set robots.count=8 --set 'sources[0].distance_m=2' "
      "--set 'sources[1].distance_m=2' --set controller.params.p_go_home=0.01";
  const fs::path in_process = p.run_in_process(scenario, options);
  const fs::path launched = p.launch(scenario, options);
  const auto a = read_json(in_process / "summary.json");
  const auto b = read_json(launched / "summary.json");
  REQUIRE(a["ticks"] == 600);
  REQUIRE(b["trajectory_hash"] == a["trajectory_hash"]);
  REQUIRE(b["missed_commands"] == 0);
  for (const char* key : {"committed_final", "uncommitted_final", "items_retrieved",
                          "discoveries", "commitment_switches", "in_nest_share_mean"}) {
    INFO(key);
    CHECK(b[key] == a[key]);
  }
  CHECK(slurp(launched / "timeseries.csv") == slurp(in_process / "timeseries.csv"));
}
