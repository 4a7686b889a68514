// Study 2's controller (nss_foraging, spec section 4) on hand-made sensor frames: recruitment
// and cross-inhibition only in the nest at their probabilities, abandonment at P_L, the forced
// modes, and a committed robot at an empty source. Counts over many seeded trials are checked
// against binomial bounds (5 standard deviations).
#include <catch2/catch.hpp>
#include <cmath>
#include <memory>
#include <vector>

#include "support/source_answers.h"
#include "swarm/control/controller.h"
#include "swarm/studies/load_balancing/nss_foraging_controller.h"
#include "swarm/control/social_odometry.h"

using namespace swarm;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A controller for robot 0 of run `seed` with `params` over the defaults.
std::unique_ptr<NssForagingController> make(std::uint64_t seed, nlohmann::json params,
                                            std::vector<Vec2> sources = {}) {
  auto c = std::make_unique<NssForagingController>();
  ControllerContext ctx;
  ctx.robot_id = 0;
  ctx.run_seed = seed;
  ctx.params = std::move(params);
  ctx.true_sources = std::move(sources);
  c->init(ctx);
  return c;
}

/// A still robot's frame (no wheel travel) on `ground`.
SensorFrame frame(Tick tick, GroundColour ground) {
  SensorFrame f;
  f.robot_id = 0;
  f.tick = tick;
  f.ground = ground;
  return f;
}

/// An answer from robot `sender` to robot 0 about the source, which then lies at (x, 0) in
/// robot 0's frame: sender seen at bearing 0, 0.5 m away.
ReceivedMessage source_answer(RobotId sender, double x) {
  return swarm_test::source_answer(sender, x, 0.5);
}

/// A frame in which the robot drove `m` metres straight ahead during the previous tick.
SensorFrame moved(Tick tick, GroundColour ground, double m) {
  SensorFrame f = frame(tick, ground);
  f.odometry_left_m = f.odometry_right_m = m;
  return f;
}

/// Makes the robot discover a source: one item seen `range_m` ahead (it commits to it).
void discover(NssForagingController& c, Tick tick, double range_m) {
  SensorFrame f = frame(tick, GroundColour::kWhite);
  f.blobs.push_back(CameraBlob{range_m, 0.0});
  c.step(f);
}

/// |count - n p| within 5 standard deviations of a binomial(n, p).
void check_binomial(std::uint64_t count, std::uint64_t n, double p) {
  const double mean = static_cast<double>(n) * p;
  const double sd = std::sqrt(static_cast<double>(n) * p * (1.0 - p));
  INFO("count " << count << " of " << n << ", expected " << mean << " +- " << 5 * sd);
  CHECK(std::abs(static_cast<double>(count) - mean) <= 5.0 * sd + 1e-9);
}

}  // namespace

TEST_CASE("nss_foraging is registered and declares P_G, P_L, P_R, P_I and force with ranges",
          "[nss]") {
  auto c = make_controller("nss_foraging");
  REQUIRE(c);
  const nlohmann::json d = c->default_params();
  CHECK(d["p_go_home"] == 0.001);
  CHECK(d["p_abandon"] == 0.001);
  CHECK(d["p_recruit"] == 0.02);
  CHECK(d["p_inhibit"] == 0.02);
  CHECK(d["force"] == "none");
  CHECK(d["rho"] == 0.5);
  CHECK_FALSE(d.contains("aggregation"));
  for (const ParamSpec& p : c->parameters()) {
    if (p.name == "p_recruit") {
      CHECK_FALSE(p.problem(0.5).size());
      CHECK(p.problem(1.5).size());
    }
    if (p.name == "force") CHECK(p.problem("sometimes").size());
  }
  CHECK(c->telemetry_spec().problem().empty());
  CHECK(c->default_measures() == std::vector<std::string>{"nss_foraging"});
}

TEST_CASE(
    "recruitment: in the nest, one draw at P_R per committed neighbour heard; the first "
    "success adopts that neighbour's source",
    "[nss]") {
  const double p = 0.3;
  const std::uint64_t trials = 3000;
  std::uint64_t committed_in_nest = 0, draws = 0, first = 0, second = 0;
  for (std::uint64_t t = 0; t < trials; ++t) {
    auto c = make(1000 + t, {{"p_recruit", p}, {"p_abandon", 0.0}});
    SensorFrame f = frame(0, GroundColour::kBlack);
    f.messages = {source_answer(3, 4.0), source_answer(5, 4.2)};  // two committed neighbours
    c->step(f);
    draws += c->recruitment_draws();
    committed_in_nest += c->committed();
    if (c->committed()) {
      // The adopted estimate is the recruiter's, in the odometric frame.
      const double x = c->agent().memory().belief(Area::kSource).position.x();
      first += std::abs(x - 4.0) < 0.01;
      second += std::abs(x - 4.2) < 0.01;
      CHECK(c->recruitment_draws() == (std::abs(x - 4.0) < 0.01 ? 1u : 2u));
    } else {
      CHECK(c->recruitment_draws() == 2);
    }
    CHECK(c->recruitments() == static_cast<std::uint64_t>(c->committed()));
  }
  CHECK(first + second == committed_in_nest);
  check_binomial(first, trials, p);
  check_binomial(second, trials, (1.0 - p) * p);
  check_binomial(committed_in_nest, trials, 1.0 - (1.0 - p) * (1.0 - p));
  CHECK(draws == 2 * trials - first);

  // Outside the nest the same answers never recruit, and no draw is made.
  for (std::uint64_t t = 0; t < 500; ++t) {
    auto c = make(5000 + t, {{"p_recruit", 1.0}});
    SensorFrame f = frame(0, GroundColour::kWhite);
    f.messages = {source_answer(3, 4.0)};
    c->step(f);
    CHECK_FALSE(c->committed());
    CHECK(c->recruitment_draws() == 0);
  }
}

TEST_CASE(
    "a neighbour's source answer stands for answer_memory_steps steps, on the steps it is "
    "heard",
    "[nss]") {
  // P_R 0 counts the draws without recruiting. The answer arrives at tick 0; the neighbour then
  // only calls (a 1-byte message), and is not heard at tick 3.
  auto c = make(3, {{"p_recruit", 0.0}, {"answer_memory_steps", 5}});
  SocialMessage call;
  call.needs = kNeedNest;
  ReceivedMessage heard;
  heard.sender = 3;
  heard.range_m = 0.5;
  encode_social_message(call, heard.payload);
  std::vector<std::uint64_t> draws;
  for (Tick k = 0; k <= 8; ++k) {
    SensorFrame f = frame(k, GroundColour::kBlack);
    if (k == 0) f.messages = {source_answer(3, 4.0)};
    if (k != 0 && k != 3) f.messages = {heard};
    c->step(f);
    draws.push_back(c->recruitment_draws());
  }
  // Ticks 0..5 are within 5 steps of the answer; tick 3 has no message from it.
  CHECK(draws == std::vector<std::uint64_t>{1, 2, 3, 3, 4, 5, 5, 5, 5});
  CHECK_FALSE(c->committed());

  // A later answer from the same neighbour renews it; outside the nest nothing is drawn.
  auto d = make(4, {{"p_recruit", 0.0}, {"answer_memory_steps", 1}});
  SensorFrame out = frame(0, GroundColour::kWhite);
  out.messages = {source_answer(3, 4.0)};
  d->step(out);
  CHECK(d->recruitment_draws() == 0);
  SensorFrame in = frame(1, GroundColour::kBlack);
  in.messages = {heard};
  d->step(in);  // 1 step after the answer: it stands
  CHECK(d->recruitment_draws() == 1);
  in.tick = 2;
  d->step(in);  // 2 steps after: gone
  CHECK(d->recruitment_draws() == 1);
}

TEST_CASE("cross-inhibition fires only in the nest, at P_I per neighbour of another source heard",
          "[nss]") {
  const double p = 0.25;
  const std::uint64_t trials = 3000;
  std::uint64_t inhibited = 0, draws = 0;
  for (std::uint64_t t = 0; t < trials; ++t) {
    auto c = make(20000 + t, {{"p_inhibit", p}, {"p_abandon", 0.0}});
    discover(*c, 0, 0.6);  // own source 0.6 m ahead
    REQUIRE(c->committed());
    SensorFrame f = frame(1, GroundColour::kBlack);
    f.messages = {source_answer(3, 9.0)};  // another source, 8.4 m from its own
    c->step(f);
    draws += c->inhibition_draws();
    inhibited += !c->committed();
    CHECK(c->inhibitions() == static_cast<std::uint64_t>(!c->committed()));
  }
  CHECK(draws == trials);
  check_binomial(inhibited, trials, p);

  // Two neighbours of other sources: two draws (one when the first succeeds).
  inhibited = draws = 0;
  for (std::uint64_t t = 0; t < trials; ++t) {
    auto c = make(30000 + t, {{"p_inhibit", p}, {"p_abandon", 0.0}});
    discover(*c, 0, 0.6);
    SensorFrame f = frame(1, GroundColour::kBlack);
    f.messages = {source_answer(3, 9.0), source_answer(5, 12.0)};
    c->step(f);
    draws += c->inhibition_draws();
    inhibited += !c->committed();
  }
  check_binomial(inhibited, trials, 1.0 - (1.0 - p) * (1.0 - p));
  CHECK(draws >= trials);
  CHECK(draws <= 2 * trials);

  for (std::uint64_t t = 0; t < 300; ++t) {
    // Outside the nest: no draw, committed; an answer about its own source: aggregated, no draw.
    auto c = make(40000 + t, {{"p_inhibit", 1.0}, {"p_abandon", 0.0}});
    discover(*c, 0, 0.6);
    SensorFrame out = frame(1, GroundColour::kWhite);
    out.messages = {source_answer(3, 9.0)};
    c->step(out);
    CHECK(c->committed());
    SensorFrame same = frame(2, GroundColour::kBlack);
    same.messages = {source_answer(4, 1.0)};  // 0.4 m from its own estimate: the same source
    c->step(same);
    CHECK(c->committed());
    CHECK(c->inhibition_draws() == 0);
  }
}

TEST_CASE("a committed robot abandons its source at P_L per step", "[nss]") {
  const double p = 0.01;
  const int steps = 100;
  const std::uint64_t trials = 2000;
  std::uint64_t abandoned = 0;
  for (std::uint64_t t = 0; t < trials; ++t) {
    auto c = make(60000 + t, {{"p_abandon", p}});
    discover(*c, 0, 0.6);  // commits at the end of step 0; steps 1..100 draw
    for (int k = 1; k <= steps && c->committed(); ++k) c->step(frame(k, GroundColour::kWhite));
    if (!c->committed()) {
      ++abandoned;
      CHECK(c->abandonments() == 1);
      CHECK(c->state() != NssForagingController::State::kToSource);
    }
  }
  check_binomial(abandoned, trials, 1.0 - std::pow(1.0 - p, steps));
}

TEST_CASE("forced uncommitted: a found source is never remembered and sends the robot home",
          "[nss]") {
  auto c = make(7, {{"force", "uncommitted"}, {"p_recruit", 1.0}});
  // Leave the nest once so the nest is known, then find items.
  c->step(frame(0, GroundColour::kBlack));
  c->step(moved(1, GroundColour::kWhite, 1.0));
  REQUIRE(c->agent().memory().knows(Area::kNest));
  for (Tick k = 2; k < 400; ++k) {
    SensorFrame f = frame(k, k % 3 == 0 ? GroundColour::kBlack : GroundColour::kWhite);
    if (k % 5 == 0) f.blobs.push_back(CameraBlob{0.5, 0.3});
    f.messages = {source_answer(3, 4.0)};
    c->step(f);
    CHECK_FALSE(c->committed());
  }
  CHECK(c->discoveries() > 0);
  CHECK(c->recruitment_draws() == 0);

  // One discovery from explore: to the nest, nothing stored.
  auto d = make(8, {{"force", "uncommitted"}, {"p_go_home", 0.0}});
  d->step(frame(0, GroundColour::kBlack));
  d->step(moved(1, GroundColour::kWhite, 1.0));  // nest stored 0.5 m behind
  REQUIRE(d->state() == NssForagingController::State::kExplore);
  discover(*d, 2, 0.5);
  CHECK(d->discoveries() == 1);
  CHECK(d->state() == NssForagingController::State::kToNest);
  CHECK_FALSE(d->committed());
}

TEST_CASE("forced committed_perfect: the robot always knows nest and source, never abandons",
          "[nss]") {
  auto c = make(9, {{"force", "committed_perfect"}, {"p_abandon", 1.0}, {"p_inhibit", 1.0}},
                {Vec2(6.0, 0.0)});
  CHECK(c->needs_true_pose());
  for (Tick k = 0; k < 2000; ++k) {
    SensorFrame f = frame(k, k % 2 ? GroundColour::kBlack : GroundColour::kWhite);
    f.has_true_pose = true;
    f.true_pose = Pose{0.01 * static_cast<double>(k % 100), 0.0, 0.0};
    f.messages = {source_answer(3, 9.0)};
    c->step(f);
    REQUIRE(c->committed());
    REQUIRE(c->agent().memory().knows(Area::kNest));
    // The source estimate is the true source seen from the true pose.
    const Vec2 s = c->agent().memory().belief(Area::kSource).position;
    CHECK((s - Vec2(6.0 - f.true_pose.x_m, 0.0)).norm() < 1e-9);
  }
  CHECK(c->abandonments() == 0);
  CHECK(c->inhibitions() == 0);
}

TEST_CASE("a committed robot that reaches its source and finds no item becomes uncommitted",
          "[nss]") {
  auto c = make(11, {{"p_abandon", 0.0}});
  discover(*c, 0, 0.05);  // the item is right there: its estimate is reached at once
  REQUIRE(c->committed());
  // The item is gone (taken by another robot): no blob any more.
  c->step(frame(1, GroundColour::kWhite));
  c->step(frame(2, GroundColour::kWhite));
  CHECK_FALSE(c->committed());
  CHECK(c->empty_source_losses() == 1);
  CHECK(c->state() == NssForagingController::State::kExplore);
}

TEST_CASE("in the nest a carried item is dropped at once; the robot leaves for its source",
          "[nss]") {
  auto c = make(12, {{"p_abandon", 0.0}});
  discover(*c, 0, 0.6);
  SensorFrame f = frame(1, GroundColour::kBlack);
  f.gripper_holding = true;
  const ActuatorCommand cmd = c->step(f);
  CHECK(c->state() == NssForagingController::State::kInNest);
  CHECK(cmd.gripper == GripperAction::kDrop);
  c->step(frame(2, GroundColour::kWhite));
  CHECK(c->state() == NssForagingController::State::kToSource);
  CHECK(c->telemetry().numbers[6] == 1.0);  // items_delivered
}

TEST_CASE("the telemetry counts the robot's recruitments, abandonments and empty-source losses",
          "[nss]") {
  auto number = [](const NssForagingController& c, const char* name) {
    const TelemetrySpec spec = c.telemetry_spec();
    const Telemetry t = c.telemetry();
    REQUIRE(t.numbers.size() == spec.numbers.size());
    for (std::size_t i = 0; i < spec.numbers.size(); ++i) {
      if (spec.numbers[i].name == name) return t.numbers[i];
    }
    FAIL("no telemetry number " << name);
    return -1.0;
  };
  auto c = make(13, {{"p_abandon", 0.0}, {"p_recruit", 1.0}});
  CHECK(number(*c, "recruitments") == 0.0);
  discover(*c, 0, 0.05);  // commits; the item then vanishes: an empty source
  c->step(frame(1, GroundColour::kWhite));
  c->step(frame(2, GroundColour::kWhite));
  REQUIRE_FALSE(c->committed());
  CHECK(number(*c, "discoveries") == 1.0);
  CHECK(number(*c, "empty_source_losses") == 1.0);
  CHECK(number(*c, "recruitments") == 0.0);
  SensorFrame f = frame(3, GroundColour::kBlack);  // in the nest, a committed neighbour: P_R = 1
  f.messages = {source_answer(3, 4.0)};
  c->step(f);
  REQUIRE(c->committed());
  CHECK(number(*c, "recruitments") == 1.0);
  CHECK(number(*c, "abandonments") == 0.0);

  auto a = make(14, {{"p_abandon", 1.0}});  // abandons at its first committed step
  discover(*a, 0, 0.6);
  a->step(frame(1, GroundColour::kWhite));
  REQUIRE_FALSE(a->committed());
  CHECK(number(*a, "abandonments") == 1.0);
  CHECK(number(*a, "empty_source_losses") == 0.0);
  CHECK(number(*a, "recruitments") == 0.0);
}

TEST_CASE("nss_foraging messages fit the 10-byte payload and are study 1's format", "[nss]") {
  auto c = make(13, {});
  SensorFrame f = frame(0, GroundColour::kBlack);
  f.messages = {source_answer(3, 4.0)};
  for (Tick k = 0; k < 50; ++k) {
    f.tick = k;
    const ActuatorCommand cmd = c->step(f);
    REQUIRE(cmd.broadcast);
    CHECK(cmd.message.size() <= 10);
    SocialMessage m;
    CHECK(decode_social_message(cmd.message, m));
    CHECK((m.needs & kNeedNest));
  }
}
