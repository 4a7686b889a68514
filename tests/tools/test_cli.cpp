// The `swarm` command line as a user runs it: exit codes, messages, the run directory.
#include <sys/stat.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "support/cli.h"
#include "support/files.h"
#include "support/limited_run.h"
#include "support/sweep.h"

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

TEST_CASE(
    "a directory, /dev/null or a FIFO is no scenario: each command taking one exits 2 at "
    "once, naming what it is",
    "[cli][errors][input]") {
  TempDir dir;
  const std::string fifo = (dir.path / "scenario.fifo").string();
  REQUIRE(mkfifo(fifo.c_str(), 0644) == 0);
  const std::string out = (dir.path / "out").string();
  const std::string experiment =
      dir.write("e.yaml", "scenario: " + fifo + "\nset: {duration_s: 1}\n");
  const std::string exp_dir =
      dir.write("d.yaml", "scenario: " + dir.path.string() + "\nset: {duration_s: 1}\n");
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"run", dir.path.string(), "--out", out}, "is a directory, not a file"},
      {{"run", "/dev/null", "--out", out}, "is a character device, not a file"},
      {{"run", fifo, "--out", out}, "is a FIFO, not a file"},
      {{"check", fifo}, "is a FIFO, not a file"},
      {{"check", dir.path.string()}, "is a directory, not a file"},
      {{"launch", fifo, "--out", out, "--domain", "27"}, "is a FIFO, not a file"},
      {{"launch", "/dev/null", "--out", out, "--domain", "27"}, "is a character device"},
      {{"experiment", fifo, "--out", out}, "is a FIFO, not a file"},
      {{"experiment", "/dev/null", "--out", out, "--dry-run"}, "is a character device"},
      {{"experiment", experiment, "--out", out}, "is a FIFO, not a file"},
      {{"experiment", exp_dir, "--out", out, "--dry-run"}, "is a directory, not a file"},
  };
  for (const Case& c : cases) {
    std::string line;
    for (const auto& a : c.args) line += " " + a;
    INFO("swarm" << line);
    // The guard ends a command that blocks on the FIFO: that is a failure, not a hang.
    const Result r = swarm_test::swarm_limited(c.args, std::size_t{4} << 30, 60);
    INFO(r.output);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Catch::Contains(c.says));
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("a seed outside 0 to 2^64 - 1 is refused by every command, not wrapped",
          "[cli][errors][seed]") {
  TempDir dir;
  const std::string rw = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  const std::string out = (dir.path / "out").string();
  for (const std::string seed :
       {"-1", "99999999999999999999", "18446744073709551616", "0x10", "1e3", "+5", "seven", "''"}) {
    INFO("--seed " << seed);
    Result r = swarm("check " + rw + " --seed " + seed);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Catch::Contains("--seed"));
    CHECK_THAT(r.output, Catch::Contains("a seed is an integer from 0 to 18446744073709551615"));
    r = swarm("run " + rw + " --seed " + seed + " --out " + out);
    CHECK(r.code == 2);
    r = swarm("launch " + rw + " --seed " + seed + " --domain 27 --out " + out);
    CHECK(r.code == 2);
    CHECK_FALSE(fs::exists(out));
  }
  // The ends of the range are seeds, written in decimal whatever the leading zeros.
  Result r = swarm("check " + rw + " --seed 18446744073709551615");
  CHECK(r.code == 0);
  CHECK_THAT(r.output, Catch::Contains("seed: 18446744073709551615"));
  r = swarm("check " + rw + " --seed 010");
  CHECK(r.code == 0);
  CHECK_THAT(r.output, Catch::Contains("seed: 10\n"));
  r = swarm("check " + rw + " --seed 0");
  CHECK(r.code == 0);
  CHECK_THAT(r.output, Catch::Contains("seed: 0\n"));
  // The world server takes the same option.
  const Result w = swarm_test::shell(std::string(SWARM_BIN_DIR) + "/world_server " + rw +
                                     " --seed -1 --domain 27 --out " + out);
  CHECK(w.code == 2);
  CHECK_THAT(w.output, Catch::Contains("a seed is"));
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("an override without a value is refused naming its key, not taken as the default",
          "[cli][errors]") {
  TempDir dir;
  const std::string rw = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  for (const std::string set : {"robots.count=", "'robots.count=  '", "robots.count=~",
                                "robots.count=null", "sources[0].distance_m="}) {
    INFO("--set " << set);
    const std::string key = set.substr(set[0] == '\'' ? 1 : 0, set.find('=') - (set[0] == '\''));
    Result r = swarm("check " + rw + " --set " + set);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Catch::Contains("--set: " + key + ": no value after '='"));
    r = swarm("run " + rw + " --set " + set + " --out " + (dir.path / "out").string());
    CHECK(r.code == 2);
    CHECK_FALSE(fs::exists(dir.path / "out"));
  }
  // An empty text is a value.
  CHECK(swarm("check " + rw + " --set \"controller.name=''\"").code == 2);  // no such controller
  CHECK(swarm("check " + rw + " --set robots.count=7").code == 0);
}

TEST_CASE("a bad command line exits 2 naming what is wrong, never with CLI11's own codes",
          "[cli][errors][exit_codes]") {
  const std::string rw = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  Result r = swarm("frobnicate " + rw);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Catch::Contains("unknown command 'frobnicate'"));
  CHECK_THAT(r.output, Catch::Contains("run, check"));
  CHECK_THAT(r.output, Catch::Contains("experiment"));
  for (const std::string& args : std::vector<std::string>{
           "", "run", "run " + rw + " --threads 0", "run " + rw + " --bogus",
           "run " + rw + " --duration soon", "check " + rw + " extra", "experiment",
           "launch " + rw + " --domain 9999", "export", "clean-shm"}) {
    INFO("swarm " << args);
    r = swarm(args);
    CHECK(r.code == 2);
    CHECK_FALSE(r.output.empty());
  }
  CHECK(swarm("--help").code == 0);
  CHECK(swarm("run --help").code == 0);
  for (const char* program : {"world_server", "robot_agent", "comm_bridge"}) {
    INFO(program);
    r = swarm_test::shell(std::string(SWARM_BIN_DIR) + "/" + program + " --bogus");
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Catch::Contains("Run with --help for more information"));
    CHECK(swarm_test::shell(std::string(SWARM_BIN_DIR) + "/" + program + " --help").code == 0);
  }
}

TEST_CASE(
    "the README's table of exit codes has a row for each code of exit_codes.h, and only "
    "those",
    "[cli][exit_codes]") {
  const std::string header = swarm_test::slurp(std::string(SWARM_SOURCE_DIR) +
                                               "/robot_agent/include/swarm/robot/exit_codes.h");
  const std::string readme = swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/README.md");
  std::set<std::string> codes;
  const std::regex constant(R"(inline constexpr int kExit\w+ = (\d+);)");
  for (std::sregex_iterator it(header.begin(), header.end(), constant), end; it != end; ++it) {
    codes.insert((*it)[1]);
  }
  REQUIRE(codes.size() >= 5);
  const auto start = readme.find("## Exit codes");
  REQUIRE(start != std::string::npos);
  const std::string section = readme.substr(start, readme.find("\n## ", start + 1) - start);
  std::set<std::string> rows;
  const std::regex row(R"(\n\| (\d+) \|)");
  for (std::sregex_iterator it(section.begin(), section.end(), row), end; it != end; ++it) {
    rows.insert((*it)[1]);
  }
  CHECK(rows == codes);
}
