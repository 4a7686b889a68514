#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "swarm/control/navigation.h"
#include "swarm/robot/geometry.h"

using swarm::kPi;
using swarm::Vec2;

namespace {

/// Unit vector at angle a (robot frame).
Vec2 at_angle(double a) { return Vec2(std::cos(a), std::sin(a)); }

/// A wheel law with base `base` and clamp `max`, no aim offset.
swarm::WheelLaw law_with(double base, double max) {
  swarm::WheelLaw law;
  law.base_speed_mps = base;
  law.max_speed_mps = max;
  law.max_turn_rad = kPi / 2;
  law.aim_offset_rad = 0.0;
  return law;
}

/// A proximity ring of `n` sensors, none detecting.
std::vector<swarm::ProximityReading> quiet_ring(int n) {
  std::vector<swarm::ProximityReading> ring(n);
  for (int i = 0; i < n; ++i) ring[i].angle_rad = swarm::wrap_angle(2 * kPi * i / n);
  return ring;
}

}  // namespace

// ---- goal vector ------------------------------------------------------------------------------

TEST_CASE("goal_towards gives a unit vector to the target and zero at the origin", "[nav]") {
  const Vec2 g = swarm::goal_towards(Vec2(3.0, 4.0));
  CHECK(g.x() == Approx(0.6));
  CHECK(g.y() == Approx(0.8));
  CHECK(swarm::goal_towards(Vec2::Zero()).norm() == 0.0);
}

// ---- wheel law --------------------------------------------------------------------------------

TEST_CASE("wheel law drives a target straight ahead at the base speed on both wheels", "[nav]") {
  const auto [left, right] = swarm::wheel_speeds(Vec2(2.0, 0.0), law_with(0.2, 0.3));
  CHECK(left == Approx(0.2));
  CHECK(right == Approx(0.2));
}

TEST_CASE("wheel law at alpha = +pi/4 gives half and one and a half base speed", "[nav]") {
  SECTION("unclamped when the base speed leaves room") {
    const auto [left, right] = swarm::wheel_speeds(at_angle(kPi / 4), law_with(0.1, 0.3));
    CHECK(left == Approx(0.05));
    CHECK(right == Approx(0.15));
  }
  SECTION("the outer wheel is clamped to the maximum speed") {
    const auto [left, right] = swarm::wheel_speeds(at_angle(kPi / 4), law_with(0.3, 0.3));
    CHECK(left == Approx(0.15));
    CHECK(right == Approx(0.3));
  }
  SECTION("mirror image for alpha = -pi/4") {
    const auto [left, right] = swarm::wheel_speeds(at_angle(-kPi / 4), law_with(0.1, 0.3));
    CHECK(left == Approx(0.15));
    CHECK(right == Approx(0.05));
  }
}

TEST_CASE("wheel law stops the inner wheel when |alpha| >= alpha_M", "[nav]") {
  const swarm::WheelLaw law = law_with(0.1, 0.3);
  for (double alpha : {kPi / 2, 2.0, 3.0, kPi - 1e-9}) {
    const auto [left, right] = swarm::wheel_speeds(at_angle(alpha), law);
    CHECK(left == Approx(0.0).margin(1e-12));
    CHECK(right == Approx(0.2));
    const auto [left_m, right_m] = swarm::wheel_speeds(at_angle(-alpha), law);
    CHECK(left_m == Approx(0.2));
    CHECK(right_m == Approx(0.0).margin(1e-12));
  }
}

TEST_CASE("wheel law gives zero speeds for a zero direction vector", "[nav]") {
  const auto [left, right] = swarm::wheel_speeds(Vec2::Zero(), law_with(0.3, 0.3));
  CHECK(left == 0.0);
  CHECK(right == 0.0);
}

TEST_CASE("default wheel law: base is max speed, e-puck aims 30 degrees right", "[nav]") {
  const swarm::WheelLaw marx =
      swarm::default_wheel_law(swarm::default_robot_spec(swarm::RobotKind::kMarxbot));
  CHECK(marx.base_speed_mps == Approx(0.30));
  CHECK(marx.max_speed_mps == Approx(0.30));
  CHECK(marx.max_turn_rad == Approx(kPi / 2));
  CHECK(marx.aim_offset_rad == 0.0);

  const swarm::WheelLaw epuck =
      swarm::default_wheel_law(swarm::default_robot_spec(swarm::RobotKind::kEpuck));
  CHECK(epuck.base_speed_mps == Approx(0.10));
  CHECK(epuck.max_speed_mps == Approx(0.10));
  CHECK(epuck.aim_offset_rad == Approx(-kPi / 6));
}

TEST_CASE("e-puck with a target straight ahead turns right by the 30 degree offset", "[nav]") {
  const swarm::WheelLaw law =
      swarm::default_wheel_law(swarm::default_robot_spec(swarm::RobotKind::kEpuck));
  const auto [left, right] = swarm::wheel_speeds(Vec2(1.0, 0.0), law);
  // alpha = -pi/6 -> turn fraction 1/3: left = 4/3 base (clamped to max), right = 2/3 base.
  CHECK(left > right);
  CHECK(left == Approx(0.10));
  CHECK(right == Approx(0.10 * 2.0 / 3.0));
  // A target 30 degrees to the left is then dead ahead.
  const auto [l30, r30] = swarm::wheel_speeds(at_angle(kPi / 6), law);
  CHECK(l30 == Approx(0.10));
  CHECK(r30 == Approx(0.10));
}

// ---- long-range avoidance ---------------------------------------------------------------------

TEST_CASE("long-range avoidance points away from a neighbour", "[nav]") {
  const double bearing = 0.7;
  const Vec2 v = swarm::long_range_avoidance({{1, 0.4, bearing}}, 1.0);
  CHECK(v.norm() == Approx(0.6));  // (D_M - 0.4) / D_M
  CHECK(v.dot(at_angle(bearing)) == Approx(-0.6));
}

TEST_CASE("long-range avoidance is zero beyond D_M and at zero range", "[nav]") {
  CHECK(swarm::long_range_avoidance({{1, 1.0, 0.3}}, 1.0).norm() == 0.0);
  CHECK(swarm::long_range_avoidance({{1, 1.5, 0.3}}, 1.0).norm() == 0.0);
  CHECK(swarm::long_range_avoidance({{1, 0.0, 0.3}}, 1.0).norm() == 0.0);
  CHECK(swarm::long_range_avoidance({}, 1.0).norm() == 0.0);
}

TEST_CASE("long-range avoidance sums neighbours and grows as they come closer", "[nav]") {
  // Two symmetric neighbours ahead-left and ahead-right push straight back.
  const Vec2 v = swarm::long_range_avoidance({{1, 0.5, 0.5}, {2, 0.5, -0.5}}, 1.0);
  CHECK(v.y() == Approx(0.0).margin(1e-12));
  CHECK(v.x() == Approx(-2 * 0.5 * std::cos(0.5)));
  const double far = swarm::long_range_avoidance({{1, 0.8, 0.0}}, 1.0).norm();
  const double near = swarm::long_range_avoidance({{1, 0.2, 0.0}}, 1.0).norm();
  CHECK(near > far);
}

// ---- short-range avoidance --------------------------------------------------------------------

TEST_CASE("short-range avoidance opposes the firing sensor", "[nav]") {
  auto ring = quiet_ring(8);
  ring[1].detected = true;  // 45 degrees left
  ring[1].distance_m = 0.05;
  const Vec2 s = swarm::short_range_avoidance(ring, 0.1);
  CHECK(s.norm() == Approx(0.5));
  CHECK(s.dot(at_angle(ring[1].angle_rad)) == Approx(-0.5));
}

TEST_CASE("short-range avoidance grows as the distance shrinks and ignores quiet sensors",
          "[nav]") {
  auto ring = quiet_ring(8);
  ring[0].distance_m = 0.0;  // not detected: ignored whatever the distance
  CHECK(swarm::short_range_avoidance(ring, 0.1).norm() == 0.0);

  ring[0].detected = true;
  double previous = -1.0;
  for (double d : {0.09, 0.06, 0.03, 0.0}) {
    ring[0].distance_m = d;
    const double magnitude = swarm::short_range_avoidance(ring, 0.1).norm();
    CHECK(magnitude > previous);
    previous = magnitude;
  }
  CHECK(previous == Approx(1.0));
  ring[0].distance_m = 0.5;  // beyond D_S: clamped, contributes nothing
  CHECK(swarm::short_range_avoidance(ring, 0.1).norm() == Approx(0.0).margin(1e-12));
}

TEST_CASE("direction vector is the weighted sum of goal and avoidance", "[nav]") {
  const Vec2 d = swarm::direction_vector(Vec2(1, 0), Vec2(0, 1), Vec2(-1, -1), {2.0, 3.0, 0.5});
  CHECK(d.x() == Approx(1.5));
  CHECK(d.y() == Approx(2.5));
}

// ---- wrapped Cauchy ---------------------------------------------------------------------------

namespace {

/// Mean of cos(p theta) and sin(p theta) over `n` wrapped Cauchy draws.
std::pair<double, double> trig_moment(double rho, int p, int n, std::uint64_t seed) {
  swarm::Rng rng(seed);
  double c = 0, s = 0;
  for (int i = 0; i < n; ++i) {
    const double theta = swarm::wrapped_cauchy(rng, rho);
    c += std::cos(p * theta);
    s += std::sin(p * theta);
  }
  return {c / n, s / n};
}

}  // namespace

TEST_CASE("wrapped Cauchy has mean resultant length rho (trigonometric moments rho^p)",
          "[nav][statistical]") {
  // Each moment has standard deviation <= 1 per draw, so the standard error is <= 1/sqrt(n)
  // = 0.0022; the bound is about 5 standard errors.
  constexpr int kDraws = 200000;
  for (double rho : {0.2, 0.5, 0.9}) {
    for (int p = 1; p <= 3; ++p) {
      const auto [c, s] = trig_moment(rho, p, kDraws, 42 + p);
      INFO("rho = " << rho << ", p = " << p);
      CHECK(c == Approx(std::pow(rho, p)).margin(0.011));
      CHECK(s == Approx(0.0).margin(0.011));
    }
  }
}

TEST_CASE("wrapped Cauchy draws lie in [-pi, pi]", "[nav]") {
  swarm::Rng rng(7);
  for (int i = 0; i < 10000; ++i) {
    const double theta = swarm::wrapped_cauchy(rng, 0.5);
    REQUIRE(theta >= -kPi);
    REQUIRE(theta <= kPi);
  }
}

TEST_CASE("wrapped Cauchy with rho = 0 is uniform on [-pi, pi]", "[nav][statistical]") {
  constexpr int kDraws = 160000;
  constexpr int kBins = 16;
  std::vector<int> bins(kBins, 0);
  swarm::Rng rng(11);
  for (int i = 0; i < kDraws; ++i) {
    const double theta = swarm::wrapped_cauchy(rng, 0.0);
    REQUIRE(theta >= -kPi);
    REQUIRE(theta < kPi);
    ++bins[static_cast<int>((theta + kPi) / (2 * kPi) * kBins)];
  }
  // Pearson chi-square with 15 degrees of freedom; 37.7 is its 0.999 quantile.
  const double expected = static_cast<double>(kDraws) / kBins;
  double chi2 = 0;
  for (int count : bins) chi2 += (count - expected) * (count - expected) / expected;
  CHECK(chi2 < 37.7);
  const auto [c, s] = trig_moment(0.0, 1, kDraws, 12);
  CHECK(c == Approx(0.0).margin(0.01));
  CHECK(s == Approx(0.0).margin(0.01));
}

// ---- random walk ------------------------------------------------------------------------------

TEST_CASE("random walk renews its direction exactly every period", "[nav]") {
  for (double rho : {0.0, 0.5}) {
    constexpr int kPeriod = 7;
    swarm::RandomWalk walk(kPeriod, rho);
    swarm::Rng rng(3);
    double previous = 0.0;
    for (int step = 0; step < 10 * kPeriod; ++step) {
      walk.step(rng, 0.0);
      if (step > 0) {
        INFO("rho = " << rho << ", step " << step);
        if (step % kPeriod == 0) {
          CHECK(walk.direction_rad() != previous);
        } else {
          CHECK(walk.direction_rad() == previous);
        }
      }
      previous = walk.direction_rad();
    }
  }
}

TEST_CASE("random walk goal is the odometric direction seen from the robot's heading", "[nav]") {
  swarm::RandomWalk walk(10, 0.5);
  swarm::Rng rng(5);
  const Vec2 g0 = walk.step(rng, 0.0);
  const double direction = walk.direction_rad();
  CHECK(g0.norm() == Approx(1.0));
  CHECK(g0.x() == Approx(std::cos(direction)));
  CHECK(g0.y() == Approx(std::sin(direction)));
  // Facing the walk direction, the goal is straight ahead; the direction does not turn with us.
  const Vec2 g1 = walk.step(rng, direction);
  CHECK(walk.direction_rad() == direction);
  CHECK(g1.x() == Approx(1.0));
  CHECK(g1.y() == Approx(0.0).margin(1e-12));
  const Vec2 g2 = walk.step(rng, direction + kPi / 2);
  CHECK(g2.x() == Approx(0.0).margin(1e-12));
  CHECK(g2.y() == Approx(-1.0));
}

TEST_CASE("random walk is deterministic per seed and differs across seeds", "[nav]") {
  auto directions = [](std::uint64_t seed) {
    swarm::RandomWalk walk(3, 0.5);
    swarm::Rng rng(seed);
    std::vector<double> out;
    for (int i = 0; i < 60; ++i) {
      walk.step(rng, 0.1 * i);
      out.push_back(walk.direction_rad());
    }
    return out;
  };
  CHECK(directions(99) == directions(99));
  CHECK(directions(99) != directions(100));
}

TEST_CASE("random walk reset draws a fresh uniform direction on the next step", "[nav]") {
  swarm::RandomWalk walk(100, 0.9);
  swarm::Rng rng(8);
  walk.step(rng, 0.0);
  const double first = walk.direction_rad();
  walk.reset();
  swarm::Rng same(8);
  walk.step(same, 0.0);
  CHECK(walk.direction_rad() == first);
}

TEST_CASE("correlated random walk turns by small angles when rho is high", "[nav][statistical]") {
  swarm::RandomWalk walk(1, 0.95);
  swarm::Rng rng(21);
  walk.step(rng, 0.0);
  double previous = walk.direction_rad();
  double mean_cos_turn = 0.0;
  constexpr int kSteps = 20000;
  for (int i = 0; i < kSteps; ++i) {
    walk.step(rng, 0.0);
    mean_cos_turn += std::cos(walk.direction_rad() - previous);
    previous = walk.direction_rad();
  }
  CHECK(mean_cos_turn / kSteps == Approx(0.95).margin(0.01));
}
