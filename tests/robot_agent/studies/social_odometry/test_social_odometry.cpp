// Social odometry (spec section 3): odometry, frame change, aggregation rules, the handshake
// message and memory, and the two study-1 controllers' contract.
#include <catch2/catch.hpp>
#include <cmath>
#include <memory>
#include <vector>

#include "swarm/control/controller.h"
#include "swarm/control/odometry.h"
#include "swarm/control/social_odometry.h"
#include "swarm/studies/social_odometry/social_odometry_items_controller.h"
#include "swarm/studies/social_odometry/social_odometry_navigation_controller.h"
#include "swarm/robot/geometry.h"

using namespace swarm;

namespace {

/// A call for `needs` (kNeed* bits) without an answer.
SocialMessage call_for(std::uint8_t needs) {
  SocialMessage m;
  m.needs = needs;
  return m;
}

/// Position of world point `p` in the robot frame of world pose `pose`.
Vec2 in_frame(const Pose& pose, const Vec2& p) { return to_robot_frame(pose, p); }

/// Range and bearing of robot `other` seen from `self` (world poses).
std::pair<double, double> sight(const Pose& self, const Pose& other) {
  double range = 0, bearing = 0;
  range_bearing(self, other.x_m, other.y_m, range, bearing);
  return {range, bearing};
}

/// A random world pose in a 10 m square, any heading.
Pose random_pose(Rng& rng) {
  return Pose{10.0 * uniform01(rng) - 5.0, 10.0 * uniform01(rng) - 5.0,
              2.0 * kPi * uniform01(rng) - kPi};
}

/// A message received from `sender` seen from `receiver` (world poses), carrying `payload`.
ReceivedMessage delivered(RobotId sender, const Pose& from, const Pose& to,
                          std::vector<std::uint8_t> payload) {
  const auto [range, bearing] = sight(to, from);
  return ReceivedMessage{sender, range, bearing, std::move(payload)};
}

ControllerContext context_with(const nlohmann::json& params, RobotId id = 2) {
  ControllerContext c;
  c.robot_id = id;
  c.spec = default_robot_spec(RobotKind::kMarxbot);
  c.run_seed = 11;
  c.params = params;
  c.true_nest = Vec2(0, 0);
  c.true_sources = {Vec2(3, 0)};
  return c;
}

}  // namespace

// ---- odometry -------------------------------------------------------------------------------

TEST_CASE("odometry follows the exact arc of constant wheel travel", "[odometry]") {
  Odometry odo(0.14);
  const double l = 0.01, r = 0.02;
  for (int i = 0; i < 100; ++i) odo.integrate(l, r);
  const double w = (r - l) / 0.14;  // rad per step
  const double radius = 0.5 * (l + r) / w;
  const double theta = 100 * w;
  CHECK(odo.pose().theta_rad == Approx(wrap_angle(theta)).margin(1e-9));
  CHECK(odo.pose().x_m == Approx(radius * std::sin(theta)).margin(1e-9));
  CHECK(odo.pose().y_m == Approx(radius * (1 - std::cos(theta))).margin(1e-9));
  CHECK(odo.travelled_m() == Approx(100 * 0.015));
}

TEST_CASE("robot and odometric frames convert back and forth", "[odometry]") {
  const Pose pose{1.0, -2.0, 0.7};
  const Vec2 p(0.3, 0.4);
  const Vec2 back = to_robot_frame(pose, to_odometric(pose, p));
  CHECK(back.x() == Approx(p.x()));
  CHECK(back.y() == Approx(p.y()));
}

// ---- frame change ---------------------------------------------------------------------------

TEST_CASE("frame change gives the area's true position in the receiver's frame",
          "[social][frame]") {
  Rng rng(42);
  for (int k = 0; k < 200; ++k) {
    const Pose i = random_pose(rng), j = random_pose(rng);
    const Vec2 area(10.0 * uniform01(rng) - 5.0, 10.0 * uniform01(rng) - 5.0);
    const double gamma_i = sight(i, j).second;  // bearing of the caller j in i's frame
    const SharedArea shared = share_area(in_frame(i, area), gamma_i);
    const auto [lambda, gamma_j] = sight(j, i);
    const Vec2 got = receive_area(shared, lambda, gamma_j);
    const Vec2 want = in_frame(j, area);
    REQUIRE(got.x() == Approx(want.x()).margin(1e-9));
    REQUIRE(got.y() == Approx(want.y()).margin(1e-9));
  }
}

TEST_CASE("frame change through the handshake puts the area in the caller's odometric frame",
          "[social][frame]") {
  // Robots i (id 4) and j (id 9) at hand-made world poses, each with an odometric frame that is
  // not the world frame; i knows the nest, j asks for it.
  const std::vector<std::pair<Pose, Pose>> cases = {
      {{0, 0, 0}, {0.5, 0, kPi}},
      {{1, 1, 0.3}, {1.2, 1.5, -2.0}},
      {{-3, 2, 2.5}, {-3.4, 2.3, 1.0}},
      {{4, -4, -1.5}, {4.1, -3.5, 0.2}},
  };
  const Vec2 nest_world(0.7, -0.4);
  for (const auto& [pi, pj] : cases) {
    // Odometric pose of each robot = its world pose seen from a made-up odometric origin.
    const Pose origin_i{2.0, -1.0, 0.4}, origin_j{-1.0, 3.0, -2.2};
    auto odo_pose = [](const Pose& origin, const Pose& world) {
      const Vec2 p = to_robot_frame(origin, Vec2(world.x_m, world.y_m));
      return Pose{p.x(), p.y(), wrap_angle(world.theta_rad - origin.theta_rad)};
    };
    const Pose oi = odo_pose(origin_i, pi), oj = odo_pose(origin_j, pj);

    SocialOdometryMemory i, j;
    i.store(Area::kNest, to_robot_frame(origin_i, nest_world));
    Rng rng(1);
    std::vector<std::uint8_t> call, answer;
    j.compose(kNeedNest, false, oj, {}, 10, call);
    REQUIRE(call.size() == kCallBytes);
    i.receive({delivered(9, pj, pi, call)}, {}, 4, oi, Aggregation::kWeightedAverage, 10.0, rng);
    const auto [range_ij, bearing_ij] = sight(pi, pj);
    i.compose(0, false, oi, {NeighbourReading{9, range_ij, bearing_ij}}, 10, answer);
    REQUIRE(answer.size() == kAnswerBytes);
    REQUIRE(j.receive({delivered(4, pi, pj, answer)}, {}, 9, oj, Aggregation::kWeightedAverage,
                      10.0, rng) == 1);
    REQUIRE(j.knows(Area::kNest));
    const Vec2 want = to_robot_frame(origin_j, nest_world);
    const Vec2 got = j.belief(Area::kNest).position;
    REQUIRE((got - want).norm() < 0.005);  // mm and 1e-4 rad quantisation
  }
}

// ---- aggregation ----------------------------------------------------------------------------

TEST_CASE("weighted average weights positions by confidence and averages confidences",
          "[social][aggregation]") {
  const Belief b = aggregate_weighted_average({Vec2(0, 0), 1.0}, {Vec2(2, 4), 3.0});
  CHECK(b.position.x() == Approx(1.5));
  CHECK(b.position.y() == Approx(3.0));
  CHECK(b.confidence == Approx(2.0));
}

TEST_CASE("weighted average with the mean confidence weighs contributions by recency, with the "
          "summed one alike",
          "[social][aggregation]") {
  // Own (0, 0) at c = 1 meets three neighbours in turn, at (4, 0), (4, 0), (0, 0), each c = 1.
  // Mean (spec 3.2): (0 + 4)/2 = 2, c 1; (2 + 4)/2 = 3, c 1; (3 + 0)/2 = 1.5: the last one met
  // weighs 1/2, the one before 1/4, ... Sum: 2 at c 2; (2*2 + 4)/3 = 8/3 at c 3;
  // (3 * 8/3 + 0)/4 = 2 at c 4: the plain average of the four estimates, (0 + 4 + 4 + 0)/4.
  const std::vector<Vec2> met = {Vec2(4, 0), Vec2(4, 0), Vec2(0, 0)};
  Belief mean{Vec2(0, 0), 1.0}, sum{Vec2(0, 0), 1.0};
  for (const Vec2& p : met) {
    mean = aggregate_weighted_average(mean, {p, 1.0}, WaConfidence::kMean);
    sum = aggregate_weighted_average(sum, {p, 1.0}, WaConfidence::kSum);
  }
  CHECK(mean.position.x() == Approx(1.5));
  CHECK(mean.confidence == Approx(1.0));
  CHECK(sum.position.x() == Approx(2.0));
  CHECK(sum.confidence == Approx(4.0));
  // The rule reaches the memory through the controller parameter.
  SocialOdometryNavigationController c;
  nlohmann::json params = c.default_params();
  CHECK(params.at("wa_confidence") == "mean");
  params["wa_confidence"] = "median";
  CHECK_THROWS_WITH(c.init(context_with(params, 2)), Catch::Contains("wa_confidence"));
}

TEST_CASE("hard switch keeps the more confident pair and one's own on a tie",
          "[social][aggregation]") {
  const Belief own{Vec2(1, 1), 2.0};
  CHECK(aggregate_hard_switch(own, {Vec2(5, 5), 3.0}).position.x() == Approx(5.0));
  CHECK(aggregate_hard_switch(own, {Vec2(5, 5), 1.0}).position.x() == Approx(1.0));
  const Belief tie = aggregate_hard_switch(own, {Vec2(5, 5), 2.0});
  CHECK(tie.position.x() == Approx(1.0));
  CHECK(tie.confidence == Approx(2.0));
}

TEST_CASE("random switch adopts with probability c_i / (c_j + c_i)", "[social][aggregation]") {
  Rng rng(stream_seed(3, 0, RandomPurpose::kController));
  const Belief own{Vec2(0, 0), 1.0}, received{Vec2(1, 0), 3.0};
  const int n = 40000;
  int adopted = 0;
  for (int k = 0; k < n; ++k)
    adopted += aggregate_random_switch(own, received, rng).position.x() > 0.5;
  // p = 0.75, standard deviation of the frequency sqrt(p (1 - p) / n) ~ 0.0022: 5 sigma bound.
  CHECK(static_cast<double>(adopted) / n == Approx(0.75).margin(0.011));
  int adopted_low = 0;
  for (int k = 0; k < n; ++k) {
    adopted_low += aggregate_random_switch({Vec2(0, 0), 9.0}, received, rng).position.x() > 0.5;
  }
  CHECK(static_cast<double>(adopted_low) / n == Approx(0.25).margin(0.011));
}

TEST_CASE("fermi acts as a hard switch at large beta and averages at small beta",
          "[social][aggregation]") {
  const Belief own{Vec2(0, 0), 2.0}, received{Vec2(4, 0), 1.0};
  const Belief large = aggregate_fermi(own, received, 1000.0);
  CHECK(large.position.x() == Approx(0.0).margin(1e-9));
  CHECK(large.confidence == Approx(2.0));
  const Belief large_rev = aggregate_fermi(received, own, 1000.0);
  CHECK(large_rev.position.x() == Approx(0.0).margin(1e-9));
  const Belief small = aggregate_fermi(own, received, 1e-9);
  CHECK(small.position.x() == Approx(2.0).margin(1e-6));
  CHECK(small.confidence == Approx(1.5).margin(1e-6));
  // In between: k = 1 / (1 + e^{-beta (c_j - c_i)}).
  const double k = 1.0 / (1.0 + std::exp(-1.0));
  CHECK(aggregate_fermi(own, received, 1.0).position.x() == Approx((1 - k) * 4.0));
}

TEST_CASE("a robot without an estimate adopts what it receives in every mechanism",
          "[social][aggregation]") {
  Rng rng(5);
  const Belief none{}, received{Vec2(3, -2), 0.2};
  for (Aggregation m : {Aggregation::kFermi, Aggregation::kHardSwitch, Aggregation::kRandomSwitch,
                        Aggregation::kWeightedAverage}) {
    const Belief b = aggregate(m, none, received, 10.0, rng);
    CHECK(b.position.x() == Approx(3.0));
    CHECK(b.position.y() == Approx(-2.0));
    CHECK(b.confidence == Approx(0.2));
    const Belief own{Vec2(1, 1), 0.5};
    CHECK(aggregate(m, own, Belief{}, 10.0, rng).position.x() == Approx(1.0));
  }
  CHECK(aggregate(Aggregation::kPerfectInformation, Belief{Vec2(1, 1), 1.0}, received, 10.0, rng)
            .position.x() == Approx(1.0));
}

TEST_CASE("aggregation mechanisms parse from their scenario names", "[social][aggregation]") {
  for (const char* name : {"fermi", "hs", "rs", "wa", "pi"}) {
    REQUIRE(aggregation_from_string(name));
    CHECK(to_string(*aggregation_from_string(name)) == name);
  }
  CHECK_FALSE(aggregation_from_string("WA"));
}

// ---- message and memory ---------------------------------------------------------------------

TEST_CASE("the handshake message fits 10 bytes and round-trips within its quantisation",
          "[social][message]") {
  SocialMessage m;
  m.needs = kNeedSource;
  m.has_answer = true;
  m.area = Area::kNest;
  m.target = 513;
  m.shared = SharedArea{7.6543, -2.5};
  m.confidence = 1.0 / 12.3;
  std::vector<std::uint8_t> bytes;
  encode_social_message(m, bytes);
  REQUIRE(bytes.size() == kAnswerBytes);
  REQUIRE(bytes.size() <= 10);
  SocialMessage back;
  REQUIRE(decode_social_message(bytes, back));
  CHECK(back.needs == kNeedSource);
  CHECK(back.has_answer);
  CHECK(back.area == Area::kNest);
  CHECK(back.target == 513);
  CHECK(back.shared.distance_m == Approx(7.6543).margin(0.0005));
  CHECK(back.shared.alpha_rad == Approx(-2.5).margin(1e-4));
  CHECK(back.confidence == Approx(1.0 / 12.3).epsilon(2e-4));

  SocialMessage at_area = m;
  at_area.confidence = kMaxConfidence;
  encode_social_message(at_area, bytes);
  REQUIRE(decode_social_message(bytes, back));
  CHECK(back.confidence == Approx(kMaxConfidence));

  encode_social_message(call_for(kNeedNest | kNeedSource), bytes);
  CHECK(bytes.size() == kCallBytes);
  CHECK_FALSE(decode_social_message({0x01, 0, 0, 0}, back));  // not tagged
  CHECK_FALSE(decode_social_message({}, back));
}

TEST_CASE("confidence is the inverse of the distance travelled since the area",
          "[social][memory]") {
  SocialOdometryMemory mem;
  CHECK(mem.belief(Area::kNest).confidence == 0.0);
  mem.store(Area::kNest, Vec2(1, 2));
  CHECK(mem.belief(Area::kNest).confidence == Approx(kMaxConfidence));  // floored at 0.01 m
  mem.travel(4.0);
  CHECK(mem.belief(Area::kNest).confidence == Approx(0.25));
  CHECK(mem.belief(Area::kSource).confidence == 0.0);
  mem.forget(Area::kNest);
  CHECK_FALSE(mem.knows(Area::kNest));
}

TEST_CASE("leaving an area stores the mean of the entry and exit points", "[social][memory]") {
  SocialOdometryMemory mem;
  mem.observe_ground(GroundColour::kWhite, Vec2(-1, 0));
  AreaCrossings c = mem.observe_ground(GroundColour::kGrey, Vec2(-0.4, 0.2));
  CHECK(c.entered[1]);
  CHECK(mem.knows(Area::kSource));
  CHECK(mem.inside(Area::kSource));
  mem.travel(0.8);
  mem.observe_ground(GroundColour::kGrey, Vec2(0.0, 0.2));
  c = mem.observe_ground(GroundColour::kWhite, Vec2(0.4, 0.2));
  CHECK(c.exited[1]);
  CHECK_FALSE(mem.inside(Area::kSource));
  CHECK(mem.belief(Area::kSource).position.x() == Approx(0.0));
  CHECK(mem.belief(Area::kSource).position.y() == Approx(0.2));
  CHECK(mem.belief(Area::kSource).confidence == Approx(kMaxConfidence));
  CHECK(mem.last_visited() == Area::kSource);
  CHECK_FALSE(mem.knows(Area::kNest));
}

TEST_CASE("an explorer shares all it knows, a travelling robot only its last visited area",
          "[social][memory]") {
  SocialOdometryMemory mem;
  mem.store(Area::kNest, Vec2(1, 0));
  mem.store(Area::kSource, Vec2(5, 0));  // visited last
  Rng rng(1);
  const Pose me{0, 0, 0};
  std::vector<std::uint8_t> call, out;
  encode_social_message(call_for(kNeedNest), call);
  mem.receive({ReceivedMessage{7, 0.5, 0.0, call}}, {}, 3, me, Aggregation::kHardSwitch, 0, rng);
  mem.compose(0, false, me, {}, 10, out);
  CHECK(out.empty());  // asked for the nest, the source was visited last: nothing to say
  mem.compose(0, true, me, {}, 10, out);
  SocialMessage m;
  REQUIRE(decode_social_message(out, m));
  CHECK(m.has_answer);
  CHECK(m.area == Area::kNest);
  CHECK(m.target == 7);
}

TEST_CASE("answers alternate between areas and callers on successive ticks", "[social][memory]") {
  SocialOdometryMemory mem;
  mem.store(Area::kNest, Vec2(1, 0));
  mem.store(Area::kSource, Vec2(5, 0));
  Rng rng(1);
  std::vector<std::uint8_t> both, nest, out;
  encode_social_message(call_for(kNeedNest | kNeedSource), both);
  encode_social_message(call_for(kNeedNest), nest);
  const std::vector<ReceivedMessage> calls = {{2, 0.5, 1.0, both}, {8, 0.6, -1.0, nest}};
  std::vector<std::pair<int, Area>> seen;
  for (int tick = 0; tick < 6; ++tick) {
    mem.receive(calls, {}, 3, Pose{}, Aggregation::kHardSwitch, 0, rng);
    mem.compose(0, true, Pose{}, {}, 10, out);
    SocialMessage m;
    REQUIRE(decode_social_message(out, m));
    seen.emplace_back(m.target, m.area);
  }
  const std::vector<std::pair<int, Area>> cycle = {
      {2, Area::kNest}, {2, Area::kSource}, {8, Area::kNest}};
  for (int k = 0; k < 6; ++k) CHECK(seen[k] == cycle[k % 3]);
}

TEST_CASE("an answer meant for another robot is ignored", "[social][memory]") {
  SocialOdometryMemory mem;
  Rng rng(1);
  SocialMessage m;
  m.has_answer = true;
  m.target = 5;
  m.shared = SharedArea{2.0, 0.0};
  m.confidence = 1.0;
  std::vector<std::uint8_t> bytes;
  encode_social_message(m, bytes);
  CHECK(mem.receive({ReceivedMessage{1, 0.5, 0.0, bytes}}, {}, 6, Pose{},
                    Aggregation::kWeightedAverage, 0, rng) == 0);
  CHECK_FALSE(mem.knows(Area::kNest));
  CHECK(mem.receive({ReceivedMessage{1, 0.5, 0.0, bytes}}, {}, 5, Pose{},
                    Aggregation::kWeightedAverage, 0, rng) == 1);
  CHECK(mem.knows(Area::kNest));
}

// ---- encounters ---------------------------------------------------------------------------

namespace {

/// Robot `sender`'s answer to robot `target` about `area`, read at range 0.5 m, bearing 0: the
/// sender faces the receiver (alpha = -pi puts the area straight ahead of the receiver), so the
/// area lies at (0.5 + dy, 0) in the receiver's frame.
ReceivedMessage answer_from(RobotId sender, RobotId target, Area area, double dy, double c) {
  SocialMessage m;
  m.has_answer = true;
  m.area = area;
  m.target = static_cast<std::uint16_t>(target);
  m.shared = SharedArea{dy, -kPi};
  m.confidence = c;
  ReceivedMessage r{sender, 0.5, 0.0, {}};
  encode_social_message(m, r.payload);
  return r;
}

/// The range-and-bearing reading of robot `id` 0.5 m ahead.
NeighbourReading seen(RobotId id) { return NeighbourReading{id, 0.5, 0.0}; }

}  // namespace

TEST_CASE("a neighbour's answer about an area is aggregated once per encounter",
          "[social][encounter]") {
  // Own nest (0, 0) with d = 4 m (c = 1/4); the neighbour answers (2, 0) with c = 1/4. Weighted
  // average: ((0, 0) / 4 + (2, 0) / 4) / (1/2) = (1, 0), c = 1/4. Repeats of the same answer
  // during the encounter change nothing.
  SocialOdometryMemory mem;  // gap: 10 ticks
  mem.store(Area::kNest, Vec2(0, 0));
  mem.travel(4.0);
  Rng rng(1);
  const ReceivedMessage a = answer_from(7, 3, Area::kNest, 1.5, 0.25);
  CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
  CHECK(mem.belief(Area::kNest).position.x() == Approx(1.0).margin(1e-3));
  CHECK(mem.belief(Area::kNest).confidence == Approx(0.25).epsilon(1e-4));
  for (int tick = 0; tick < 30; ++tick) {
    CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 0);
  }
  CHECK(mem.belief(Area::kNest).position.x() == Approx(1.0).margin(1e-3));
  // The same neighbour's answer about the other area is a first one: aggregated.
  const ReceivedMessage b = answer_from(7, 3, Area::kSource, 4.5, 0.5);
  CHECK(mem.receive({b}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
  CHECK(mem.belief(Area::kSource).position.x() == Approx(5.0).margin(1e-3));
  // Another neighbour is another encounter.
  CHECK(mem.receive({answer_from(8, 3, Area::kNest, 1.5, 0.25)}, {seen(7), seen(8)}, 3, Pose{},
                    Aggregation::kWeightedAverage, 0, rng) == 1);
  // (1, 0) and (2, 0), both c = 1/4: (1.5, 0).
  CHECK(mem.belief(Area::kNest).position.x() == Approx(1.5).margin(1e-3));
}

TEST_CASE("an encounter ends after the gap without perceiving the neighbour",
          "[social][encounter]") {
  Rng rng(1);
  const ReceivedMessage a = answer_from(7, 3, Area::kNest, 1.5, 0.25);
  auto memory_with_nest = [](int gap) {
    SocialOdometryMemory mem(gap);
    mem.store(Area::kNest, Vec2(0, 0));
    mem.travel(4.0);
    return mem;
  };
  SECTION("seen without messages in between: one encounter") {
    SocialOdometryMemory mem = memory_with_nest(10);
    CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
    for (int tick = 0; tick < 50; ++tick) {
      mem.receive({}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng);
    }
    CHECK(mem.receive({a}, {}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 0);
  }
  SECTION("9 ticks unperceived: the same encounter; 10: a new one") {
    for (const int unseen : {9, 10}) {
      SocialOdometryMemory mem = memory_with_nest(10);
      CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
      for (int tick = 0; tick < unseen; ++tick) {
        mem.receive({}, {}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng);
      }
      // The answer again: (1, 0) and (2, 0) at c = 1/4 average to (1.5, 0).
      const int got = mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng);
      CHECK(got == (unseen >= 10 ? 1 : 0));
      CHECK(mem.belief(Area::kNest).position.x() == Approx(unseen >= 10 ? 1.5 : 1.0).margin(1e-3));
    }
  }
  SECTION("gap 0: every answer is aggregated") {
    SocialOdometryMemory mem = memory_with_nest(0);
    // x after k answers: x_k = (x_{k-1} + 2) / 2 = 2 - 2^(1 - k)... starting from 0: 1, 1.5, 1.75.
    for (int k = 0; k < 3; ++k) {
      CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
    }
    CHECK(mem.belief(Area::kNest).position.x() == Approx(1.75).margin(1e-3));
  }
  SECTION("reset forgets encounters") {
    SocialOdometryMemory mem = memory_with_nest(10);
    CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
    mem.reset();
    CHECK(mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kWeightedAverage, 0, rng) == 1);
    CHECK(mem.belief(Area::kNest).position.x() == Approx(2.0).margin(1e-3));  // adopted
  }
}

TEST_CASE("the memory averages with the Weighted Average confidence rule it was given",
          "[social][encounter]") {
  // Own nest (0, 0) at d = 4 m; neighbours 7 and 8 answer (2, 0) and (4, 0), c = 1/4 each.
  // Mean: (1, 0) at c 1/4, then (2.5, 0) at c 1/4. Sum: (1, 0) at c 1/2, then
  // (1/2 * 1 + 1/4 * 4) / (3/4) = (2, 0) at c 3/4: the plain average of (0, 0), (2, 0), (4, 0).
  for (const WaConfidence rule : {WaConfidence::kMean, WaConfidence::kSum}) {
    SocialOdometryMemory mem(kDefaultEncounterGapSteps, rule);
    mem.store(Area::kNest, Vec2(0, 0));
    mem.travel(4.0);
    Rng rng(1);
    mem.receive({answer_from(7, 3, Area::kNest, 1.5, 0.25)}, {seen(7)}, 3, Pose{},
                Aggregation::kWeightedAverage, 0, rng);
    mem.receive({answer_from(8, 3, Area::kNest, 3.5, 0.25)}, {seen(7), seen(8)}, 3, Pose{},
                Aggregation::kWeightedAverage, 0, rng);
    const Belief b = mem.belief(Area::kNest);
    const bool sum = rule == WaConfidence::kSum;
    CHECK(b.position.x() == Approx(sum ? 2.0 : 2.5).margin(1e-3));
    CHECK(b.confidence == Approx(sum ? 0.75 : 0.25).epsilon(1e-3));
  }
}

TEST_CASE("random switch flips one coin per encounter, not one per repeated answer",
          "[social][encounter]") {
  // Own source (0, 0) at d = 1 m (c = 1), received (2, 0) at d = 3 m (c = 1/3): p = 1/4 per
  // encounter. Repeated over a 20-tick encounter one coin per tick would adopt with
  // 1 - (3/4)^20 = 0.997.
  Rng rng(stream_seed(9, 0, RandomPurpose::kController));
  const int n = 4000;
  int adopted = 0;
  for (int k = 0; k < n; ++k) {
    SocialOdometryMemory mem;
    mem.store(Area::kSource, Vec2(0, 0));
    mem.travel(1.0);
    const ReceivedMessage a = answer_from(7, 3, Area::kSource, 1.5, 1.0 / 3.0);
    for (int tick = 0; tick < 20; ++tick) {
      mem.receive({a}, {seen(7)}, 3, Pose{}, Aggregation::kRandomSwitch, 0, rng);
    }
    adopted += mem.belief(Area::kSource).position.x() > 1.0;
  }
  // Standard deviation of the frequency sqrt(p (1 - p) / n) = 0.0068: 5 sigma bound.
  CHECK(static_cast<double>(adopted) / n == Approx(0.25).margin(0.035));
}

TEST_CASE("an answer is placed with the pose the robot had when it was measured",
          "[social][frame]") {
  // Tick 0: the robot is at odometric (0, 0, 0). Its neighbour 5, 1 m straight ahead and facing
  // the same way, answers about the nest 2 m ahead of itself: gamma^i = pi (the caller is behind
  // it), phi^i = 0, alpha = -pi; the receiver computes phi^j = 0 + (-pi) - pi = 0 and the nest at
  // (1 + 2, 0) = (3, 0) of its frame at tick 0. The message arrives in the frame of tick 1, after
  // the robot has turned (left 0.02 m, right 0.04 m of wheel travel): the nest must stay at
  // odometric (3, 0); placing it with the pose of tick 1 would put it 0.43 m away.
  SocialOdometryNavigationController c;
  c.init(context_with(c.default_params(), 2));
  SensorFrame f0;
  f0.tick = 0;
  c.step(f0);
  SensorFrame f1;
  f1.tick = 1;
  f1.odometry_left_m = 0.02;
  f1.odometry_right_m = 0.04;
  SocialMessage m;
  m.has_answer = true;
  m.area = Area::kNest;
  m.target = 2;
  m.shared = share_area(Vec2(2.0, 0.0), kPi);
  CHECK(m.shared.alpha_rad == Approx(-kPi).margin(1e-12));
  m.confidence = 0.25;
  ReceivedMessage r{5, 1.0, 0.0, {}};
  encode_social_message(m, r.payload);
  f1.messages = {r};
  f1.neighbours = {NeighbourReading{5, 1.0, -0.14}};
  c.step(f1);
  const Belief nest = c.agent().memory().belief(Area::kNest);
  REQUIRE(nest.known());
  CHECK(nest.position.x() == Approx(3.0).margin(1e-3));
  CHECK(nest.position.y() == Approx(0.0).margin(1e-3));
  const Vec2 with_new_pose = to_odometric(c.agent().pose(), Vec2(3.0, 0.0));
  CHECK((with_new_pose - nest.position).norm() > 0.4);
}

TEST_CASE("the confidence in a message is quantised on a log scale of the distance",
          "[social][message]") {
  // d = 5 m: q = round(4096 log2(5 / 0.01)) = round(36723.8) = 36724 = 0x8f74, little-endian in
  // bytes 7-8; decoded d = 0.01 * 2^(36724 / 4096) = 5.000125 m. d = 8 m: q = 39501,
  // d = 7.99968 m. The ratio of the two confidences, which weighs WA and RS, keeps 5 digits.
  SocialMessage m;
  m.has_answer = true;
  m.shared = SharedArea{1.0, 0.0};
  std::vector<std::uint8_t> bytes;
  SocialMessage back;
  m.confidence = 1.0 / 5.0;
  encode_social_message(m, bytes);
  CHECK(bytes[7] == 0x74);
  CHECK(bytes[8] == 0x8f);
  REQUIRE(decode_social_message(bytes, back));
  CHECK(1.0 / back.confidence == Approx(5.000125).epsilon(1e-6));
  const double c5 = back.confidence;
  m.confidence = 1.0 / 8.0;
  encode_social_message(m, bytes);
  CHECK(bytes[7] + 256 * bytes[8] == 39501);
  REQUIRE(decode_social_message(bytes, back));
  CHECK(1.0 / back.confidence == Approx(7.99968).epsilon(1e-6));
  CHECK(c5 / back.confidence == Approx(8.0 / 5.0).epsilon(1e-4));
  // Beyond 655 m the distance saturates (q = 65535), but stays a known estimate.
  m.confidence = 1.0 / 5000.0;
  encode_social_message(m, bytes);
  REQUIRE(decode_social_message(bytes, back));
  CHECK(1.0 / back.confidence == Approx(655.249).epsilon(1e-5));
}

// ---- controllers ----------------------------------------------------------------------------

TEST_CASE("registry creates both social odometry controllers", "[social][registry]") {
  for (const char* name : {"social_odometry_navigation", "social_odometry_items"}) {
    std::unique_ptr<Controller> c = make_controller(name);
    REQUIRE(c);
    const nlohmann::json params = c->default_params();
    CHECK(params.at("aggregation") == "wa");
    c->init(context_with(params));
    CHECK(state_of(c->telemetry_spec(), c->telemetry()) == "explore");
    CHECK(c->telemetry().numbers.size() == 7);
    CHECK_FALSE(c->needs_true_pose());
  }
}

TEST_CASE("perfect information asks for the true pose and knows the true areas",
          "[social][controller]") {
  SocialOdometryNavigationController c;
  nlohmann::json params = c.default_params();
  params["aggregation"] = "pi";
  c.init(context_with(params));
  REQUIRE(c.needs_true_pose());
  SensorFrame f;
  f.has_true_pose = true;
  f.true_pose = Pose{1.0, 1.0, kPi / 2};
  const ActuatorCommand cmd = c.step(f);
  CHECK_FALSE(cmd.broadcast);
  CHECK(state_of(c.telemetry_spec(), c.telemetry()) == "go_to_source");
  // Source (3, 0) seen from (1, 1) facing +y, in the odometric frame (origin = this pose).
  const int source = c.telemetry_spec().number_index("source_x_m");
  REQUIRE(source >= 0);
  CHECK(c.telemetry().numbers[source] == Approx(-1.0));
  CHECK(c.telemetry().numbers[source + 1] == Approx(-2.0));
}

TEST_CASE("invalid social odometry parameters are refused", "[social][controller]") {
  SocialOdometryItemsController c;
  nlohmann::json params = c.default_params();
  params["aggregation"] = "vote";
  CHECK_THROWS_AS(c.init(context_with(params)), std::invalid_argument);
  params = c.default_params();
  params["p_drop"] = 1.5;
  CHECK_THROWS_AS(c.init(context_with(params)), std::invalid_argument);
  params = c.default_params();
  params["aggregation"] = "pi";
  params["pi_source"] = 3;
  CHECK_THROWS_AS(c.init(context_with(params)), std::invalid_argument);
}

TEST_CASE("P(grabbing) defaults to v dt / (2 sigma)", "[social][controller]") {
  SocialOdometryItemsController c;
  nlohmann::json params = c.default_params();
  params["items_spread_sigma_m"] = 0.5;
  c.init(context_with(params));
  CHECK(c.p_grab() == Approx(0.30 * 0.1 / 1.0));
}

TEST_CASE("reset restores the post-init state of the social odometry controllers",
          "[social][controller]") {
  for (const char* name : {"social_odometry_navigation", "social_odometry_items"}) {
    std::unique_ptr<Controller> c = make_controller(name);
    c->init(context_with(c->default_params()));
    auto run = [&] {
      std::vector<double> out;
      ActuatorCommand last;
      for (int t = 0; t < 200; ++t) {
        SensorFrame f;
        f.tick = static_cast<Tick>(t);
        f.odometry_left_m = last.left_mps * 0.1;
        f.odometry_right_m = last.right_mps * 0.1;
        f.ground = (t / 40) % 3 == 1
                       ? GroundColour::kBlack
                       : ((t / 40) % 3 == 2 ? GroundColour::kGrey : GroundColour::kWhite);
        f.neighbours.push_back({7, 0.5, wrap_angle(0.2 * t)});
        last = c->step(f);
        out.push_back(last.left_mps);
        out.push_back(last.right_mps);
      }
      return out;
    };
    const auto first = run();
    c->reset();
    CHECK(state_of(c->telemetry_spec(), c->telemetry()) == "explore");
    CHECK(c->telemetry().numbers[c->telemetry_spec().number_index("nest_confidence")] == 0.0);
    CHECK(run() == first);
  }
}

// ---- Leave Home variants (spec 3.5) -------------------------------------------------------

TEST_CASE("once_per_visit aggregates only the last source answer heard on the nest, on leaving",
          "[social][encounter][nest]") {
  // Own source (10, 0) at d = 4 m (c = 1/4). On the nest, neighbours 7 then 8 answer the source
  // at (2, 0) and (4, 0), c = 1/4 each. The robot then travels 1 m and leaves the nest.
  // every_encounter (Weighted Average, mean): (10 + 2) / 2 = 6, then (6 + 4) / 2 = 5 at once.
  // once_per_visit: nothing on the nest; on leaving, (4, 0) aged to d = 5 m (c = 1/5) meets the
  // own (10, 0) at d = 5 m: (7, 0), c = 1/5. An answer heard off the nest is aggregated at once.
  for (const NestAggregation rule : {NestAggregation::kEveryEncounter, NestAggregation::kOncePerVisit}) {
    const bool once = rule == NestAggregation::kOncePerVisit;
    SocialOdometryMemory mem(kDefaultEncounterGapSteps, WaConfidence::kMean, rule);
    mem.store(Area::kSource, Vec2(10, 0));
    mem.travel(4.0);
    mem.observe_ground(GroundColour::kBlack, Vec2(0, 0));  // on the nest
    REQUIRE(mem.inside(Area::kNest));
    Rng rng(1);
    const auto wa = Aggregation::kWeightedAverage;
    CHECK(mem.receive({answer_from(7, 3, Area::kSource, 1.5, 0.25)}, {seen(7)}, 3, Pose{}, wa, 0,
                      rng) == (once ? 0 : 1));
    CHECK(mem.receive({answer_from(8, 3, Area::kSource, 3.5, 0.25)}, {seen(7), seen(8)}, 3,
                      Pose{}, wa, 0, rng) == (once ? 0 : 1));
    CHECK(mem.belief(Area::kSource).position.x() == Approx(once ? 10.0 : 5.0).margin(1e-3));
    // A nest answer on the nest is aggregated at once with either rule: (0, 0) at c = 100 and
    // (1, 0) at c = 100 average to (0.5, 0).
    CHECK(mem.receive({answer_from(9, 3, Area::kNest, 0.5, 100.0)}, {seen(9)}, 3, Pose{}, wa, 0,
                      rng) == 1);
    CHECK(mem.belief(Area::kNest).position.x() == Approx(0.5).margin(1e-3));
    mem.travel(1.0);
    mem.observe_ground(GroundColour::kWhite, Vec2(1, 0));  // leaves the nest
    REQUIRE_FALSE(mem.inside(Area::kNest));
    CHECK(mem.receive({}, {}, 3, Pose{}, wa, 0, rng) == (once ? 1 : 0));
    CHECK(mem.belief(Area::kSource).position.x() == Approx(once ? 7.0 : 5.0).margin(1e-3));
    CHECK(mem.belief(Area::kSource).confidence == Approx(once ? 0.2 : 0.2).epsilon(1e-3));
    CHECK(mem.receive({}, {}, 3, Pose{}, wa, 0, rng) == 0);  // once per visit
    // Off the nest: neighbour 10 answers (2, 0) at c = 1/5; aggregated at once with either rule.
    CHECK(mem.receive({answer_from(10, 3, Area::kSource, 1.5, 0.2)}, {seen(10)}, 3, Pose{}, wa, 0,
                      rng) == 1);
    CHECK(mem.belief(Area::kSource).position.x() == Approx(once ? 4.5 : 3.5).margin(1e-3));
  }
}

namespace {

/// What a robot did after it first left the nest, in a kinematic world without noise: nest
/// disc (0, 0) radius 0.5, source disc (3, 0) radius 0.5 (context_with()), the robot starting at
/// (1, 0) facing the source, perfect information (both areas known from the start).
struct AfterNestExit {
  bool left_nest = false;        // it crossed the nest once (go home -> leave home -> out)
  double exit_x = 0.0;           // where it came out, world x
  bool re_entered = false;       // it drove onto the nest again before reaching the source
  bool reached_source = false;   // it reached the source again
  double closest_m = 1e9;        // its closest distance to the nest centre meanwhile
};

AfterNestExit drive_through_nest(const std::string& nest_exit) {
  SocialOdometryNavigationController c;
  nlohmann::json params = c.default_params();
  params["aggregation"] = "pi";
  params["nest_exit"] = nest_exit;
  c.init(context_with(params));
  Odometry body(default_robot_spec(RobotKind::kMarxbot).wheel_base_m);
  AfterNestExit out;
  ActuatorCommand last;
  bool on_nest = false;
  for (int t = 0; t < 3000 && !out.reached_source; ++t) {
    body.integrate(last.left_mps * 0.1, last.right_mps * 0.1);
    const Vec2 p = body.position() + Vec2(1.0, 0.0);
    const bool nest = p.norm() <= 0.5;
    const bool source = (p - Vec2(3.0, 0.0)).norm() <= 0.5;
    SensorFrame f;
    f.tick = static_cast<Tick>(t);
    f.odometry_left_m = last.left_mps * 0.1;
    f.odometry_right_m = last.right_mps * 0.1;
    f.ground = nest ? GroundColour::kBlack : (source ? GroundColour::kGrey : GroundColour::kWhite);
    f.has_true_pose = true;
    f.true_pose = Pose{p.x(), p.y(), body.pose().theta_rad};
    if (out.left_nest) {
      out.closest_m = std::min(out.closest_m, p.norm());
      out.re_entered = out.re_entered || nest;
      out.reached_source = source;
    } else if (on_nest && !nest) {
      out.left_nest = true;
      out.exit_x = p.x();
    }
    on_nest = nest;
    last = c.step(f);
  }
  return out;
}

}  // namespace

TEST_CASE("toward_next leaves round the nest's rim when the source lies behind",
          "[social][controller][nest]") {
  // The robot comes home from the source at (3, 0) along -x, crosses the nest straight and comes
  // out on the far side (x = -0.5) with the source behind it. straight (spec 3.3): it turns back
  // and crosses the nest again. toward_next: it goes round the rim, at its exit distance plus
  // its body radius (0.5 + 0.085 m), until the source lies ahead (cos of its angle on the rim
  // >= 0.585 / 3, at about 79 deg), then heads for the source without touching the nest.
  const AfterNestExit straight = drive_through_nest("straight");
  const AfterNestExit rim = drive_through_nest("toward_next");
  for (const AfterNestExit* r : {&straight, &rim}) {
    REQUIRE(r->left_nest);
    CHECK(r->exit_x < -0.4);  // the far side
    CHECK(r->reached_source);
  }
  CHECK(straight.re_entered);
  CHECK(straight.closest_m < 0.3);  // back through the nest
  CHECK_FALSE(rim.re_entered);
  CHECK(rim.closest_m > 0.5);
  CHECK(rim.closest_m < 0.6);
}

TEST_CASE("the Leave Home variants are parameters with the spec's defaults",
          "[social][controller][nest]") {
  SocialOdometryNavigationController c;
  const nlohmann::json d = c.default_params();
  CHECK(d.at("nest_exit") == "straight");
  CHECK(d.at("nest_aggregation") == "every_encounter");
  for (const char* key : {"nest_exit", "nest_aggregation"}) {
    nlohmann::json params = d;
    params[key] = "sideways";
    CHECK_THROWS_AS(c.init(context_with(params)), std::invalid_argument);
  }
  nlohmann::json params = d;
  params["nest_exit"] = "toward_next";
  params["nest_aggregation"] = "once_per_visit";
  CHECK_NOTHROW(c.init(context_with(params)));
}
