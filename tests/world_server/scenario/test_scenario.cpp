// Scenario loading: defaults, overrides, resolved output and error reporting.
#include <catch2/catch.hpp>

#include "swarm/scenario/scenario.h"

using namespace swarm;

namespace {

std::vector<ScenarioIssue> issues_of(const std::string& yaml,
                                     const std::vector<std::string>& sets = {}) {
  try {
    parse_scenario(yaml, "bad.yaml", sets);
  } catch (const ScenarioError& e) {
    return e.issues();
  }
  return {};
}

}  // namespace

TEST_CASE("an empty scenario resolves to documented defaults", "[scenario]") {
  const Scenario sc = parse_scenario("", "empty");
  REQUIRE(sc.seed == 1);
  REQUIRE(sc.robots.count == 50);
  REQUIRE(sc.robots.spec.kind == RobotKind::kMarxbot);
  REQUIRE(sc.robots.spec.message_range_m == Approx(0.7));
  REQUIRE(sc.controller.name == "random_walk");
  REQUIRE(sc.controller.params.contains("tau_steps"));
  REQUIRE(sc.ticks() == 600);
}

TEST_CASE("the robot kind sets section-1 defaults and explicit keys override them", "[scenario]") {
  const Scenario e = parse_scenario("robots: {kind: epuck, proximity_count: 12}", "k");
  REQUIRE(e.robots.spec.kind == RobotKind::kEpuck);
  REQUIRE(e.robots.spec.max_speed_mps == Approx(0.10));
  REQUIRE(e.robots.spec.message_range_m == Approx(0.2));
  REQUIRE(e.robots.spec.proximity_count == 12);
}

TEST_CASE("command-line overrides set stable key paths, including list entries", "[scenario]") {
  const Scenario sc = parse_scenario(
      "sources: [{type: painted, distance_m: 3}]", "o",
      {"seed=42", "duration_s=12.5", "robots.kind=epuck", "robots.count=7",
       "controller.name=random_walk", "sources[0].distance_m=5", "sources[1].center=[1, 2]",
       "controller.params.rho=0.5"});
  REQUIRE(sc.seed == 42);
  REQUIRE(sc.duration_s == Approx(12.5));
  REQUIRE(sc.robots.spec.kind == RobotKind::kEpuck);
  REQUIRE(sc.robots.count == 7);
  REQUIRE(sc.sources.size() == 2);
  REQUIRE(sc.sources[0].center.x() == Approx(5.0));
  REQUIRE(sc.sources[1].center.y() == Approx(2.0));
  REQUIRE(sc.controller.params["rho"].get<double>() == Approx(0.5));
}

TEST_CASE("the resolved scenario loads back to the same scenario", "[scenario]") {
  const Scenario a = parse_scenario(
      "seed: 9\nrobots: {kind: epuck, count: 3}\nsources: [{type: items, distance_m: 2, "
      "angle_rad: 1.2}, {center: [0.1, 0.3]}]\ncomm: {collisions: capacity, capacity: 2}",
      "a");
  const std::string text = to_yaml(a);
  const Scenario b = parse_scenario(text, "resolved");
  REQUIRE(to_yaml(b) == text);
  REQUIRE(b.sources[0].center.x() == Approx(a.sources[0].center.x()));
  REQUIRE(b.comm.collisions == CollisionModel::kCapacity);
}

TEST_CASE("an unknown key is reported with its line and key path", "[scenario][errors]") {
  const auto issues = issues_of("seed: 1\nrobots:\n  count: 3\n  colour: red\n");
  REQUIRE(issues.size() == 1);
  REQUIRE(issues[0].file == "bad.yaml");
  REQUIRE(issues[0].line == 4);
  REQUIRE(issues[0].key_path == "robots.colour");
  REQUIRE_THAT(issues[0].message, Catch::Contains("unknown key"));
}

TEST_CASE("a wrong type is reported with its line and key path", "[scenario][errors]") {
  const auto issues = issues_of("seed: 1\nduration_s: long\n");
  REQUIRE(issues.size() == 1);
  REQUIRE(issues[0].line == 2);
  REQUIRE(issues[0].key_path == "duration_s");
  REQUIRE_THAT(issues[0].message, Catch::Contains("expected a number"));
}

TEST_CASE("an out-of-range value is reported with its key path", "[scenario][errors]") {
  const auto issues = issues_of("comm:\n  drop_probability: 1.5\n");
  REQUIRE(issues.size() == 1);
  REQUIRE(issues[0].line == 2);
  REQUIRE(issues[0].key_path == "comm.drop_probability");
  REQUIRE_THAT(issues[0].message, Catch::Contains("probability"));
}

TEST_CASE("every problem of a file is reported at once", "[scenario][errors]") {
  const auto issues = issues_of(
      "seed: -1\nrobots: {kind: roomba, count: 0}\ncontroller: {params: {tau_steps: x, nope: 1}}\n");
  std::vector<std::string> paths;
  for (const auto& i : issues) paths.push_back(i.key_path);
  REQUIRE_THAT(paths, Catch::UnorderedEquals(std::vector<std::string>{
                          "seed", "robots.kind", "robots.count", "controller.params.tau_steps",
                          "controller.params.nope"}));
}

TEST_CASE("a bad override is reported against --set", "[scenario][errors]") {
  const auto issues = issues_of("seed: 1\n", {"robots.count=many", "nonsense"});
  REQUIRE(issues.size() == 2);
  for (const auto& i : issues) REQUIRE(i.file == "--set");
}

TEST_CASE("discrete physics refuses a step longer than the thinnest body's radius",
          "[scenario][errors]") {
  REQUIRE_FALSE(parse_scenario("", "defaults").physics.continuous);
  // A marXbot (0.3 m/s) moves 0.03 m per step at one sub-step per 0.1 s tick.
  const std::string items = "sources: [{type: items, item_radius_m: 0.02}]\n";
  const auto issues = issues_of(items + "physics: {substeps: 1}\n");
  REQUIRE(issues.size() == 1);
  REQUIRE(issues[0].key_path == "physics.substeps");
  REQUIRE_THAT(issues[0].message, Catch::Contains("0.03 m") && Catch::Contains("0.02 m") &&
                                      Catch::Contains("physics.continuous: true"));
  REQUIRE(issues_of(items + "physics: {substeps: 2}\n").empty());
  REQUIRE(issues_of(items + "physics: {substeps: 1, continuous: true}\n").empty());
  // The check takes the robot's own radius when no item is thinner (an e-puck: 0.035 m).
  REQUIRE(issues_of("robots: {kind: epuck, max_speed_mps: 0.4}\nphysics: {substeps: 1}\n").size() ==
          1);
  const Scenario on = parse_scenario("physics: {continuous: true}", "on");
  REQUIRE(parse_scenario(to_yaml(on), "resolved").physics.continuous);
}

TEST_CASE("a missing file is an error naming the file", "[scenario][errors]") {
  try {
    load_scenario("/nonexistent/scenario.yaml");
    FAIL("no error");
  } catch (const ScenarioError& e) {
    REQUIRE(e.issues().size() == 1);
    REQUIRE(e.issues()[0].file == "/nonexistent/scenario.yaml");
  }
}
