// Study 1 scenario keys (sources_count, drawn angles) and the shipped scenarios/study1 files.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "swarm/robot/geometry.h"
#include "swarm/scenario/scenario.h"
#include "swarm/run/simulation.h"

using namespace swarm;

namespace {

std::vector<ScenarioIssue> issues_of(const std::string& yaml) {
  try {
    parse_scenario(yaml, "bad.yaml");
  } catch (const ScenarioError& e) {
    return e.issues();
  }
  return {};
}

std::string study1(const std::string& name) {
  return std::string(SWARM_SOURCE_DIR) + "/scenarios/study1/" + name + ".yaml";
}

/// Angle between the directions of two sources from the nest, in [0, pi].
double angle_between(const SourceConfig& a, const SourceConfig& b) {
  return std::abs(wrap_angle(a.angle_rad - b.angle_rad));
}

const char* kThree =
    "sources_count: 4\n"
    "sources: [{type: painted, distance_m: 5, angle_rad: 0.2}, {type: painted, distance_m: 8}]\n";

}  // namespace

TEST_CASE("sources_count repeats the last source and spaces the sources pi/M apart",
          "[scenario][study1]") {
  const Scenario sc = parse_scenario(kThree, "m");
  REQUIRE(sc.sources.size() == 4);
  CHECK(*sc.sources[0].distance_m == Approx(5.0));
  for (std::size_t k = 1; k < 4; ++k) CHECK(*sc.sources[k].distance_m == Approx(8.0));
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(sc.sources[k].angle_rad == Approx(0.2 + k * kPi / 4));
    const Vec2 expected = *sc.sources[k].distance_m * Vec2(std::cos(sc.sources[k].angle_rad),
                                                           std::sin(sc.sources[k].angle_rad));
    CHECK((sc.sources[k].center - expected).norm() < 1e-12);
  }
  // Resolved: the list is written expanded, and loads back to the same scenario.
  const std::string text = to_yaml(sc);
  CHECK(text.find("sources_count") == std::string::npos);
  const Scenario back = parse_scenario(text, "resolved");
  CHECK(back.sources.size() == 4);
  CHECK(to_yaml(back) == text);
}

TEST_CASE("a sources_count range is drawn from the seed and resolved explicitly",
          "[scenario][study1]") {
  const std::string yaml = "sources_count: [3, 6]\nsources: [{distance_m: 5}]\n";
  std::set<std::size_t> seen;
  for (int seed = 1; seed <= 40; ++seed) {
    const Scenario a = parse_scenario(yaml, "r", {"seed=" + std::to_string(seed)});
    const Scenario b = parse_scenario(yaml, "r", {"seed=" + std::to_string(seed)});
    REQUIRE(a.sources.size() == b.sources.size());
    REQUIRE(a.sources.size() >= 3);
    REQUIRE(a.sources.size() <= 6);
    seen.insert(a.sources.size());
    const Scenario resolved = parse_scenario(to_yaml(a), "resolved");
    REQUIRE(resolved.sources.size() == a.sources.size());
    REQUIRE(to_yaml(resolved) == to_yaml(a));
  }
  CHECK(seen == std::set<std::size_t>{3, 4, 5, 6});
  CHECK(parse_scenario(yaml, "r", {"sources_count=5"}).sources.size() == 5);
}

TEST_CASE("an angle range is drawn from the seed within its bounds and resolved explicitly",
          "[scenario][study1]") {
  const std::string yaml =
      "sources: [{distance_m: 5, angle_rad: 0}, {distance_m: 8, angle_rad: [1.0, 3.0]}]\n";
  std::set<double> seen;
  for (int seed = 1; seed <= 30; ++seed) {
    const Scenario a = parse_scenario(yaml, "r", {"seed=" + std::to_string(seed)});
    const double angle = a.sources[1].angle_rad;
    REQUIRE(angle >= 1.0);
    REQUIRE(angle <= 3.0);
    REQUIRE(parse_scenario(yaml, "r", {"seed=" + std::to_string(seed)}).sources[1].angle_rad ==
            angle);
    seen.insert(angle);
    const std::string text = to_yaml(a);
    const Scenario back = parse_scenario(text, "resolved");
    REQUIRE(back.sources[1].angle_rad == angle);
    REQUIRE((back.sources[1].center - a.sources[1].center).norm() < 1e-12);
  }
  CHECK(seen.size() == 30);
  // An explicit override replaces the draw.
  CHECK(parse_scenario(yaml, "r", {"sources[1].angle_rad=2.5"}).sources[1].angle_rad ==
        Approx(2.5));
}

TEST_CASE("bad sources_count and angle ranges are reported with their key paths",
          "[scenario][study1][errors]") {
  auto paths = [](const std::vector<ScenarioIssue>& issues) {
    std::vector<std::string> p;
    for (const auto& i : issues) p.push_back(i.key_path);
    return p;
  };
  CHECK(paths(issues_of("sources_count: 0\nsources: [{distance_m: 5}]\n")) ==
        std::vector<std::string>{"sources_count"});
  CHECK(paths(issues_of("sources_count: many\nsources: [{distance_m: 5}]\n")) ==
        std::vector<std::string>{"sources_count"});
  CHECK(paths(issues_of("sources_count: [6, 3]\nsources: [{distance_m: 5}]\n")) ==
        std::vector<std::string>{"sources_count"});
  CHECK(paths(issues_of("sources_count: 3\n")) == std::vector<std::string>{"sources_count"});
  CHECK(paths(issues_of("sources_count: 1\nsources: [{distance_m: 5}, {distance_m: 8}]\n")) ==
        std::vector<std::string>{"sources_count"});
  CHECK(paths(issues_of("sources_count: 3\nsources: [{distance_m: 5}, "
                        "{distance_m: 8, angle_rad: 1}]\n")) ==
        std::vector<std::string>{"sources[1].angle_rad"});
  CHECK(paths(issues_of("sources_count: 3\nsources: [{center: [1, 2]}]\n")) ==
        std::vector<std::string>{"sources[0].distance_m"});
  const auto range = issues_of("sources: [{distance_m: 5, angle_rad: [2, 1]}]\n");
  REQUIRE(paths(range) == std::vector<std::string>{"sources[0].angle_rad"});
  CHECK(range[0].line == 1);
  CHECK_THAT(range[0].message, Catch::Contains("range [lo, hi]"));
  CHECK(paths(issues_of("sources: [{distance_m: 5, angle_rad: [1, 2, 3]}]\n")) ==
        std::vector<std::string>{"sources[0].angle_rad"});
}

TEST_CASE("the study-1 scenarios carry the study's setup", "[scenario][study1]") {
  const std::vector<std::string> names = {
      "density",           "two_sources_SS",    "two_sources_SL",
      "two_sources_LL",    "multi_sources_SSS", "multi_sources_SLL",
      "multi_sources_LLL", "items_congestion",  "items_single_source",
      "items_two_sources"};
  for (const std::string& name : names) {
    INFO(name);
    const Scenario sc = load_scenario(study1(name));
    CHECK(sc.robots.count == 75);
    CHECK(sc.robots.spec.kind == RobotKind::kMarxbot);
    CHECK(sc.robots.wheel_noise);
    CHECK(sc.duration_s == Approx(1200));
    CHECK(sc.arena.shape == "circle");
    CHECK(sc.arena.radius_m == Approx(11));
    CHECK(sc.nest.center.norm() == 0.0);
    CHECK(sc.nest.radius_m == Approx(0.5));
    const bool items = name.rfind("items", 0) == 0;
    CHECK(sc.controller.name == (items ? "social_odometry_items" : "social_odometry_navigation"));
    CHECK(sc.controller.params["aggregation"] == "wa");
    for (const SourceConfig& s : sc.sources) {
      CHECK(s.type == (items ? "items" : "painted"));
      CHECK(s.radius_m == Approx(0.5));
      if (items) {
        CHECK(s.spread_sigma_m == Approx(0.5));
        CHECK(s.max_items == 35);
        CHECK(s.min_spacing_m == Approx(5 * sc.robots.spec.radius_m));
      }
    }
    const std::string text = to_yaml(sc);
    CHECK(to_yaml(parse_scenario(text, "resolved")) == text);
  }

  const Scenario density = load_scenario(study1("density"));
  REQUIRE(density.sources.size() == 1);
  CHECK(*density.sources[0].distance_m == Approx(5));
  const Scenario swept = load_scenario(
      study1("density"),
      {"sources[0].distance_m=7", "robots.count=120", "controller.params.aggregation=pi"});
  CHECK(swept.sources[0].center.x() == Approx(7));
  CHECK(swept.robots.count == 120);
  CHECK(needs_true_pose(swept));

  const std::vector<std::pair<std::string, std::pair<double, double>>> two = {
      {"two_sources_SS", {5, 5}}, {"two_sources_SL", {5, 8}}, {"two_sources_LL", {8, 8}}};
  for (const auto& [name, d] : two) {
    for (int seed = 1; seed <= 10; ++seed) {
      const Scenario sc = load_scenario(study1(name), {"seed=" + std::to_string(seed)});
      REQUIRE(sc.sources.size() == 2);
      CHECK(*sc.sources[0].distance_m == Approx(d.first));
      CHECK(*sc.sources[1].distance_m == Approx(d.second));
      const double a = angle_between(sc.sources[0], sc.sources[1]);
      CHECK(a >= kPi / 3 - 1e-12);
      CHECK(a <= kPi + 1e-12);
    }
  }

  const std::vector<std::pair<std::string, std::vector<double>>> multi = {
      {"multi_sources_SSS", {5, 5}}, {"multi_sources_SLL", {5, 8}}, {"multi_sources_LLL", {8, 8}}};
  for (const auto& [name, d] : multi) {
    for (int seed = 1; seed <= 10; ++seed) {
      const Scenario sc = load_scenario(study1(name), {"seed=" + std::to_string(seed)});
      const std::size_t m = sc.sources.size();
      REQUIRE(m >= 3);
      REQUIRE(m <= 6);
      CHECK(*sc.sources[0].distance_m == Approx(d[0]));
      for (std::size_t k = 1; k < m; ++k) {
        CHECK(*sc.sources[k].distance_m == Approx(d[1]));
        CHECK(angle_between(sc.sources[k - 1], sc.sources[k]) == Approx(kPi / m));
      }
    }
  }

  const Scenario single =
      load_scenario(study1("items_single_source"), {"sources[0].rate_per_s=0.1"});
  REQUIRE(single.sources.size() == 1);
  CHECK(*single.sources[0].distance_m == Approx(6.5));
  CHECK(single.sources[0].rate_per_s == Approx(0.1));
  CHECK(load_scenario(study1("items_congestion")).sources[0].infinite);
  const Scenario items_two = load_scenario(study1("items_two_sources"));
  REQUIRE(items_two.sources.size() == 2);
  CHECK(*items_two.sources[0].distance_m == Approx(5));
  CHECK(items_two.sources[0].rate_per_s == Approx(0.1));
  CHECK(*items_two.sources[1].distance_m == Approx(8));
  CHECK(items_two.sources[1].rate_per_s == Approx(1.0));
}

TEST_CASE("every study-1 scenario runs and reports the study-1 measures", "[scenario][study1]") {
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(SWARM_SOURCE_DIR) + "/scenarios/study1")) {
    INFO(entry.path().string());
    const Scenario sc = load_scenario(entry.path().string(), {"duration_s=3"});
    const nlohmann::json s = run_in_process(sc, RunOptions{});
    CHECK(s["ticks"] == 30);
    CHECK(s["committed_final"].size() == sc.sources.size());
    CHECK(s["items_retrieved"].size() == sc.sources.size());
    for (const char* key : {"uncommitted_final", "nest_error_mean_m", "nest_error_robots",
                            "switches"}) {
      CHECK(s.contains(key));
    }
    // Round trips for the navigation task, items delivered for the items task.
    CHECK(s.contains(sc.controller.name == "social_odometry_items" ? "items_delivered"
                                                                    : "round_trips"));
  }
}
