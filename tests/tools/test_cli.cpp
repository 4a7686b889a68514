// The `swarm` command line as a user runs it: exit codes, messages, the run directory.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;

using swarm_test::Result;
using swarm_test::swarm;
using swarm_test::TempDir;

TEST_CASE("swarm check exits 2 and names the key of an unknown key, wrong type, out-of-range value",
          "[cli][errors]") {
  TempDir dir;
  const auto unknown = dir.write("u.yaml", "seed: 1\nrobots:\n  cuont: 3\n");
  const auto type = dir.write("t.yaml", "robots:\n  count: lots\n");
  const auto range = dir.write("r.yaml", "comm:\n  drop_probability: -0.5\n");
  Result r = swarm("check " + unknown);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains(unknown + ":3: robots.cuont: unknown key"));
  r = swarm("check " + type);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains(type + ":2: robots.count: expected an integer"));
  r = swarm("check " + range);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains(range + ":2: comm.drop_probability: must be a probability"));
  r = swarm("check " + dir.path.string() + "/missing.yaml");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("missing.yaml: cannot open"));
}

TEST_CASE("swarm check exits 2 naming the key of a controller parameter out of its range or "
          "not one of its choices, and writes nothing",
          "[cli][errors][params]") {
  TempDir dir;
  const auto sc = dir.write("so.yaml", "controller:\n  name: social_odometry_navigation\n"
                                       "  params:\n    rho: 1.5\n    aggregation: avg\n");
  Result r = swarm("check " + sc);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains(sc + ":4: controller.params.rho: must be in [0, 1)"));
  CHECK_THAT(r.output, Catch::Contains(sc + ":5: controller.params.aggregation: must be one of "
                                            "fermi, hs, rs, wa, pi"));
  const auto rw = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  r = swarm("check " + rw + " --set controller.params.rho=1.5");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("--set: controller.params.rho: must be in [0, 1)"));
  r = swarm("run " + rw + " --set controller.params.tau_steps=0 --out " + (dir.path / "out").string());
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("controller.params.tau_steps: must be in [1, 1e+06]"));
  CHECK_FALSE(fs::exists(dir.path / "out"));
}

TEST_CASE("swarm check --list-params prints a controller's parameters with their ranges",
          "[cli][params]") {
  Result r = swarm("check --list-params social_odometry_items");
  CHECK(r.code == 0);
  CHECK_THAT(r.output, Catch::Contains("rho"));
  CHECK_THAT(r.output, Catch::Contains("[0, 1)"));
  CHECK_THAT(r.output, Catch::Contains("one of fermi, hs, rs, wa, pi"));
  CHECK_THAT(r.output, Catch::Contains("p_drop"));
  CHECK_THAT(r.output, Catch::Contains("telemetry number items_delivered"));
  CHECK_THAT(r.output, Catch::Contains("default measures: motion messages items social_odometry"));
  r = swarm("check --list-params nobody");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("random_walk"));
}

TEST_CASE("swarm launch refuses a DDS domain whose ports do not fit, before starting anything",
          "[cli][errors]") {
  TempDir dir;
  const auto sc = dir.write("s.yaml", "robots: {count: 1}\n");
  const Result r = swarm("launch " + sc + " --domain 59 --out " + (dir.path / "out").string());
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("DDS domain 59 is out of range 0..57"));
  CHECK_FALSE(fs::exists(dir.path / "out"));
}

TEST_CASE("swarm run on a bad scenario writes nothing", "[cli][errors]") {
  TempDir dir;
  const auto bad = dir.write("bad.yaml", "robots: {count: -3}\n");
  const Result r = swarm("run " + bad + " --out " + (dir.path / "out").string());
  REQUIRE(r.code == 2);
  REQUIRE_FALSE(fs::exists(dir.path / "out"));
}

TEST_CASE("swarm run writes the run directory with the summary fields", "[cli]") {
  TempDir dir;
  const std::string out = (dir.path / "run").string();
  const Result r = swarm("run " + std::string(SWARM_SOURCE_DIR) +
                         "/scenarios/random_walk.yaml --duration 3 --seed 4 --threads 2 --record "
                         "--set robots.count=12 --set robots.placement.radius_m=1 --out " + out);
  INFO(r.output);
  REQUIRE(r.code == 0);
  for (const char* f : {"scenario.resolved.yaml", "summary.json", "timeseries.csv", "recording.mcap"}) {
    REQUIRE(fs::exists(fs::path(out) / f));
  }
  std::ifstream in(fs::path(out) / "summary.json");
  const auto s = nlohmann::json::parse(in);
  for (const char* k : {"seed", "ticks", "robots", "sim_time_s", "wall_time_s",
                        "robot_steps_per_s", "trajectory_hash"}) {
    REQUIRE(s.contains(k));
  }
  REQUIRE(s["seed"] == 4);
  REQUIRE(s["ticks"] == 30);
  REQUIRE(s["robots"] == 12);
  REQUIRE(s["messages_delivered"].get<double>() > 0);
  // One time-series row per simulated second, t = 0..3.
  std::ifstream ts(fs::path(out) / "timeseries.csv");
  int lines = 0;
  for (std::string line; std::getline(ts, line);) ++lines;
  REQUIRE(lines == 1 + 4);
  // The resolved scenario runs again to the same trajectory.
  const std::string again = (dir.path / "again").string();
  REQUIRE(swarm("run " + out + "/scenario.resolved.yaml --out " + again).code == 0);
  std::ifstream in2(fs::path(again) / "summary.json");
  REQUIRE(nlohmann::json::parse(in2)["trajectory_hash"] == s["trajectory_hash"]);
}
