// Study 1 measures of the run recorder: commitment, switches, nest error, round trips, and the
// files they go to (summary.json, timeseries.csv, switches.csv, recording_items.csv).
#include <stdlib.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/robot/geometry.h"
#include "swarm/run/run_recorder.h"
#include "swarm/measures/social_odometry/social_odometry_measure.h"
#include "swarm/run/simulation.h"
#include "swarm/physics/world.h"

using namespace swarm;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    char pattern[] = "/tmp/swarm-measures-XXXXXX";
    path = mkdtemp(pattern);
  }
  ~TempDir() { fs::remove_all(path); }
};

std::vector<std::string> lines_of(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

/// Telemetry of a robot at odometric pose `odo` knowing the nest at `nest` and the source at
/// `source` (odometric frame); confidence 0 leaves an area unknown.
/// (The navigation controller's telemetry shape: its six estimate numbers, then round_trips.)
Telemetry knowing(const Pose& odo, const Vec2& nest, double c_nest, const Vec2& source,
                  double c_source, std::uint32_t round_trips = 0) {
  Telemetry t;
  t.state = 3;  // go_home
  t.has_odometry = true;
  t.odometry_pose = odo;
  t.numbers = {nest.x(), nest.y(), c_nest, source.x(), source.y(), c_source,
               static_cast<double>(round_trips)};
  return t;
}

/// Where the navigation controller's estimates are.
const EstimateNumbers kAt = EstimateNumbers::of(
    make_controller("social_odometry_navigation")->telemetry_spec());

/// Two robots at fixed poses, two painted sources at (4, 0) and (0, 4), nest at the origin.
const char* kTwoSources =
    "seed: 2\nduration_s: 10\n"
    "robots: {count: 2, wheel_noise: false, placement: {shape: poses, poses: [[1, 0, 0], "
    "[0, 1, 1.5707963267948966]]}}\n"
    "arena: {shape: open}\n"
    "sources: [{type: painted, center: [4, 0]}, {type: painted, center: [0, 4]}]\n"
    "controller: {name: social_odometry_navigation}\n";

}  // namespace

TEST_CASE("odometric estimates map to the world through the robot's true and odometric poses",
          "[study1][measures]") {
  // Odometric frame = the robot's start frame; the robot has not moved: true pose (1, 2, pi/2).
  const Pose truth{1.0, 2.0, kPi / 2};
  const Vec2 w = odometric_to_world(Vec2(1.0, 0.0), Pose{0, 0, 0}, truth);
  CHECK(w.x() == Approx(1.0));
  CHECK(w.y() == Approx(3.0));
  // After turning and driving, the same world point seen through the new poses.
  const Pose odo{0.5, 0.5, 1.0};
  const Pose moved{1.0 - 0.5, 2.0 + 0.5, kPi / 2 + 1.0};
  const Vec2 w2 = odometric_to_world(Vec2(1.0, 0.0), odo, moved);
  CHECK(w2.x() == Approx(1.0));
  CHECK(w2.y() == Approx(3.0));
}

TEST_CASE(
    "a robot is committed to the true source closest to its mapped estimate, only when it "
    "knows both areas",
    "[study1][measures]") {
  const Scenario sc = parse_scenario(kTwoSources, "two");
  const Pose truth{0.0, 0.0, kPi / 2};  // facing +y: odometric +x is world +y
  CHECK(committed_source(knowing(Pose{}, Vec2::Zero(), 1.0, Vec2(3.5, 0.5), 0.2), kAt, truth,
                         sc.sources) == 1);
  CHECK(committed_source(knowing(Pose{}, Vec2::Zero(), 1.0, Vec2(0.5, -3.0), 0.2), kAt, truth,
                         sc.sources) == 0);
  CHECK(committed_source(knowing(Pose{}, Vec2::Zero(), 0.0, Vec2(3.5, 0.5), 0.2), kAt, truth,
                         sc.sources) == -1);
  CHECK(committed_source(knowing(Pose{}, Vec2::Zero(), 1.0, Vec2(3.5, 0.5), 0.0), kAt, truth,
                         sc.sources) == -1);
  CHECK(committed_source(Telemetry{}, kAt, truth, sc.sources) == -1);
  CHECK(nest_error(knowing(Pose{}, Vec2(0.3, 0.4), 1.0, Vec2::Zero(), 0.0), kAt, truth, Vec2::Zero()) ==
        Approx(0.5));
  CHECK(nest_error(Telemetry{}, kAt, truth, Vec2::Zero()) < 0.0);
}

TEST_CASE("the recorder counts commitment, switches, round trips and nest error and writes them",
          "[study1][measures]") {
  const Scenario sc = parse_scenario(kTwoSources, "two");
  World world(sc);
  const TempDir dir;
  RunRecorder recorder(sc, dir.path.string(), false);
  // Robot 0 at (1, 0) facing +x, odometric frame = world frame shifted to its start.
  // Robot 1 at (0, 1) facing +y.
  const Pose odo{0, 0, 0};
  const Telemetry to_source0 = knowing(odo, Vec2(-1.0, 0.0), 1.0, Vec2(3.0, 0.0), 0.5, 1);
  const Telemetry to_source1 = knowing(odo, Vec2(-1.0, 0.2), 1.0, Vec2(-1.0, 4.0), 0.5, 2);
  const Telemetry robot1 = knowing(odo, Vec2(-1.0, 0.0), 1.0, Vec2(0.0, 0.0), 0.0, 3);  // no source
  const std::vector<const ActuatorCommand*> none(2, nullptr);
  recorder.observe(world, CommStats{}, {to_source0, robot1});
  for (int t = 0; t < 25; ++t) {
    world.apply(none);
    world.step();
    recorder.observe(world, CommStats{}, {t < 12 ? to_source0 : to_source1, robot1});
  }
  const nlohmann::json s = recorder.finish(1.0, {to_source1, robot1});
  CHECK(s["committed_final"] == nlohmann::json::array({0, 1}));
  CHECK(s["uncommitted_final"] == 1);
  CHECK(s["switches"] == 1);
  CHECK(s["round_trips"] == 5);
  CHECK(s["items_retrieved"] == nlohmann::json::array({0, 0}));
  CHECK(s["nest_error_robots"] == 2);
  // Robot 0's nest estimate is 0.2 m off, robot 1's exact.
  CHECK(s["nest_error_mean_m"].get<double>() == Approx(0.1));

  const auto ts = lines_of(dir.path / "timeseries.csv");
  REQUIRE(ts.size() == 4);  // header + t = 0, 1, 2 s
  CHECK(ts[0] ==
        "time_s,tick,mean_speed_mps,distance_total_m,messages_sent,messages_delivered,"
        "messages_occluded,messages_collided,messages_dropped,messages_rejected,items_on_ground,"
        "items_carried,items_retrieved,committed_source_0,committed_source_1,uncommitted,"
        "round_trips_total,nest_error_mean_m");
  CHECK(ts[1].substr(ts[1].size() - 16) == "1,0,1,4,0.000000");
  CHECK(ts[3].substr(ts[3].size() - 16) == "0,1,1,5,0.100000");

  const auto sw = lines_of(dir.path / "switches.csv");
  REQUIRE(sw.size() == 2);
  CHECK(sw[0] == "time_s,robot,x_m,y_m,from_source,to_source");
  CHECK(sw[1] == "1.2,0,1.000000,0.000000,0,1");
}

TEST_CASE("a recorded run writes every item's position each tick", "[study1][measures]") {
  const Scenario sc = parse_scenario(
      "duration_s: 1\nrobots: {count: 2, placement: {shape: disc, radius_m: 1}}\n"
      "arena: {shape: circle, radius_m: 3}\n"
      "sources: [{type: items, distance_m: 2, max_items: 4, spread_sigma_m: 0.2, "
      "min_spacing_m: 0.1}]\n"
      "controller: {name: social_odometry_items}\n",
      "items");
  const TempDir dir;
  RunOptions options;
  options.out_dir = dir.path.string();
  options.record = true;
  run_in_process(sc, options);
  const auto rows = lines_of(dir.path / "recording_items.csv");
  REQUIRE(rows.size() == 1 + 4 * 11);  // header, 4 items at ticks 0..10
  CHECK(rows[0] == "tick,item,source,x_m,y_m,carried");
  CHECK(rows[1].rfind("0,0,0,", 0) == 0);
  CHECK(rows.back().rfind("10,3,0,", 0) == 0);
}
