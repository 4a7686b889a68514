// Study 3 in the world: the outcome classes and their tie rule, the nss_naming measure on
// hand-built observations (labels from world truth, convergence, the run's end), the shipped
// scenarios, and a 50-robot classic naming game that converges.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "swarm/studies/naming/nss_naming_controller.h"
#include "swarm/scenario/scenario.h"
#include "swarm/run/simulation.h"
#include "swarm/measures/naming/nss_naming_measure.h"

using namespace swarm;

namespace {

std::string scenario_path(const std::string& name) {
  return std::string(SWARM_SOURCE_DIR) + "/scenarios/study3/" + name;
}

/// Telemetry of an nss_naming robot at `pose` (odometric frame = world frame), committed to the
/// source at `source` (nullptr: uncommitted), holding `words` (minimal game).
Telemetry robot(const TelemetrySpec& spec, const Pose& pose, const Vec2* source,
                std::vector<std::int32_t> words) {
  Telemetry t = Telemetry::shaped(spec);
  t.has_odometry = true;
  t.odometry_pose = pose;
  t.numbers[2] = 100.0;  // nest known at (0, 0)
  if (source) {
    t.numbers[3] = source->x();
    t.numbers[4] = source->y();
    t.numbers[5] = 100.0;
  }
  t.lists[static_cast<std::size_t>(spec.list_index("inventory"))] = std::move(words);
  return t;
}

}  // namespace

TEST_CASE("selected source: more committed robots; a tie is -1", "[study3][outcome]") {
  CHECK(selected_source(10, 3) == 0);
  CHECK(selected_source(3, 10) == 1);
  CHECK(selected_source(7, 7) == -1);
}

TEST_CASE("outcome classes OO, OX, XO, XX without ties", "[study3][outcome]") {
  // label_e, selected_e, label_f, selected_f
  CHECK(outcome_name(classify_outcome(0, 0, 0, 0)) == "OO");
  CHECK(outcome_name(classify_outcome(1, 1, 1, 1)) == "OO");
  CHECK(outcome_name(classify_outcome(0, 0, 1, 0)) == "OX");
  CHECK(outcome_name(classify_outcome(1, 0, 0, 0)) == "XO");
  CHECK(outcome_name(classify_outcome(1, 0, 1, 0)) == "XX");
  // The selection may change between the two times: w_e is O when two words remained, w_f X
  // once one remained.
  CHECK(outcome_name(classify_outcome(0, 0, 0, 1)) == "OX");
}

TEST_CASE("a tie splits the run in half as the labels allow", "[study3][outcome]") {
  // Both times tied, same labels: half OO (A selected), half XX (B selected).
  OutcomeSplit s = classify_outcome(0, -1, 0, -1);
  CHECK(s.oo == 0.5);
  CHECK(s.xx == 0.5);
  CHECK(s.ox == 0.0);
  CHECK(s.xo == 0.0);
  CHECK(outcome_name(s) == "tie");
  // Both tied, different labels: half OX, half XO.
  s = classify_outcome(0, -1, 1, -1);
  CHECK(s.ox == 0.5);
  CHECK(s.xo == 0.5);
  CHECK(s.oo + s.xx == 0.0);
  // Only the last time tied: w_e is O, w_f O or X by half.
  s = classify_outcome(1, 1, 1, -1);
  CHECK(s.oo == 0.5);
  CHECK(s.ox == 0.5);
  CHECK(s.oo + s.ox + s.xo + s.xx == 1.0);
}

TEST_CASE("the nss_naming measure labels words by their inventor's true place and ends at "
          "convergence",
          "[study3][measure]") {
  Scenario sc = parse_scenario(
      "robots: {kind: epuck, count: 3, placement: {shape: poses, poses: [[0, 0], [0.5, 0], "
      "[1, 0]]}}\n"
      "arena: {shape: open}\n"
      "nest: {center: [0, 0], radius_m: 0.3}\n"
      "sources: [{distance_m: 2.5, angle_rad: 0, radius_m: 0.3},\n"
      "          {distance_m: 2.5, angle_rad: 3.141592653589793, radius_m: 0.3}]\n"
      "controller: {name: nss_naming, params: {game: classic, blind_s: 0}}\n",
      "hand");
  const TelemetrySpec spec = telemetry_spec(sc);
  NssNamingMeasure m;
  m.start(MeasureContext{sc, spec, ""});
  const Vec2 a(2.5, 0.0), b(-2.5, 0.0);
  // Robots 0 and 1 on A's side and committed to A, robot 2 at B committed to B.
  std::vector<Pose> poses{{2.5, 0.0, 0.0}, {1.0, 0.1, 0.0}, {-2.5, 0.0, 0.0}};
  std::vector<Item> items;
  ItemStats stats;
  CommStats comm;
  const WordId w1 = 1u << 12, w2 = 2u << 12;
  auto observe = [&](Tick t, std::vector<Telemetry> tel) {
    m.observe(Observation{t, poses, poses, t, tel, items, stats, comm});
  };
  const auto i1 = static_cast<std::int32_t>(w1), i2 = static_cast<std::int32_t>(w2);
  // Tick 1: robot 0 made w1 (at A), robot 2 made w2 (at B); robot 1 has none.
  observe(1, {robot(spec, poses[0], &a, {i1}), robot(spec, poses[1], &a, {}),
              robot(spec, poses[2], &b, {i2})});
  CHECK_FALSE(m.done());
  // Tick 2: two words remain, A selected (2 against 1).
  observe(2, {robot(spec, poses[0], &a, {i1}), robot(spec, poses[1], &a, {i1}),
              robot(spec, poses[2], &b, {i2, i1})});
  CHECK_FALSE(m.done());
  // Tick 3: only w1, held by every robot: converged; the run may end.
  observe(3, {robot(spec, poses[0], &a, {i1}), robot(spec, poses[1], &a, {i1}),
              robot(spec, poses[2], &b, {i1})});
  CHECK(m.done());
  nlohmann::json s;
  m.summarize(s);
  CHECK(s["converged"] == true);
  CHECK(s["convergence_time_s"].get<double>() == Approx(0.3));
  CHECK(s["final_word"] == w1);
  CHECK(s["final_word_label"] == 0);
  CHECK(s["second_last_word"] == w2);
  CHECK(s["second_last_word_label"] == 1);
  CHECK(s["selected_source"] == 0);
  CHECK(s["outcome"] == "XO");  // w_e of B (not selected), w_f of A (selected)
  CHECK(s["px_share_at_convergence"].get<double>() == Approx(1.0 / 3.0));
  CHECK(s["committed_final"] == std::vector<int>{2, 1});
  CHECK(s["words_invented"] == 2);
  // First words: robots 0 and 2 made theirs committed, robot 1 heard its own committed.
  CHECK(s["first_word_origin"]["created_committed"] == 2);
  CHECK(s["first_word_origin"]["received_committed"] == 1);
  CHECK(s["first_word_origin"]["created_uncommitted"] == 0);
}

TEST_CASE("the shipped study 3 scenarios load with the issue's defaults", "[study3][scenarios]") {
  const Scenario naming = load_scenario(scenario_path("naming.yaml"));
  CHECK(naming.controller.name == "nss_naming");
  CHECK(naming.controller.params["game"] == "spatial");
  CHECK(naming.controller.params["p_speak"] == 0.001);
  CHECK(naming.controller.params["p_inhibit"] == 0.7);
  CHECK(naming.controller.params["stop_at_convergence"] == true);
  CHECK(naming.robots.count == 50);
  CHECK(naming.robots.spec.kind == RobotKind::kEpuck);
  CHECK(naming.duration_s == 12000.0);
  REQUIRE(naming.sources.size() == 2u);
  CHECK((naming.sources[0].center - Vec2(2.5, 0.0)).norm() < 1e-9);
  CHECK((naming.sources[1].center - Vec2(-2.5, 0.0)).norm() < 1e-9);
  const Scenario foraging = load_scenario(scenario_path("foraging.yaml"));
  CHECK(foraging.controller.params["game"] == "none");
  CHECK(foraging.controller.params["p_inhibit"] == 0.7);
  const Scenario category = load_scenario(scenario_path("category.yaml"));
  CHECK(category.controller.params["game"] == "category");
  CHECK(category.controller.params["r0_m"] == 0.3);
  CHECK(category.controller.params["p_speak"] == 0.001);
  CHECK(category.controller.params["p_inhibit"] == 0.0);
  const Scenario topology = load_scenario(scenario_path("topology.yaml"));
  CHECK(topology.controller.params["force"] == "committed");
}

TEST_CASE("locked populations stay locked and are counted by neighbourhood", "[study3][topology]") {
  Scenario sc = load_scenario(scenario_path("topology.yaml"),
                              {"duration_s=260", "robots.count=10",
                               "controller.params.force_split=4"});
  const nlohmann::json s = run_in_process(sc, RunOptions{});
  CHECK(s["committed_final"] == std::vector<int>{4, 6});
  CHECK(s["uncommitted_final"] == 0);
  std::uint64_t within = 0;
  for (const auto& v : s["neighbourhood_within_hist"]) within += v.get<std::uint64_t>();
  CHECK(within == 10u * 600u);  // every robot-tick after the 200 s walk (ticks 2000..2599)
}

TEST_CASE("50 e-pucks playing the classic naming game converge to one word", "[study3][slow]") {
  // Strong cross-inhibition, P_s = 0.002: about a quarter of the seeds converge before the
  // 12000 s limit (docs/study3.md); seed 6 does, at 3112.6 s since answers_reset_on_change and
  // cross_straight (issue 13; seeds 1-5 do not), with the per-message nest rule of then (kept as
  // nest_interaction per_message: same trajectories). A change of the dynamics may need another
  // seed that converges: what is tested is that the measure ends the run there and reports it.
  Scenario sc = load_scenario(
      scenario_path("naming.yaml"),
      {"seed=6", "controller.params.game=classic", "controller.params.p_speak=0.002",
       "controller.params.nest_interaction=per_message"});
  const nlohmann::json s = run_in_process(sc, RunOptions{});
  REQUIRE(s["converged"] == true);
  CHECK(s["convergence_time_s"].get<double>() < 12000.0);
  CHECK(s["words_final"] == 1);
  CHECK(s["ticks"].get<double>() * 0.1 == Approx(s["convergence_time_s"].get<double>()).margin(0.11));
  CHECK(s["outcome"].is_string());
}
