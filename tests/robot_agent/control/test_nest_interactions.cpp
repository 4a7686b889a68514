// Recruitment and cross-inhibition once per nest visit (nest_interactions.h, spec 5 "Nest
// interactions"): the one message at the dwell's end, the dwell's length, and what the two
// controllers that share it do with the decision.

#include <catch2/catch.hpp>
#include <cmath>

#include "support/source_answers.h"
#include "swarm/control/nest_interactions.h"
#include "swarm/studies/load_balancing/nss_foraging_controller.h"
#include "swarm/studies/naming/nss_naming_controller.h"

using namespace swarm;

namespace {

SensorFrame frame(Tick tick, GroundColour ground, std::vector<ReceivedMessage> messages = {}) {
  SensorFrame f;
  f.robot_id = 0;
  f.tick = tick;
  f.ground = ground;
  f.messages = std::move(messages);
  return f;
}

NestInteractionParams per_visit(double p_leave, double p_recruit = 1.0, double p_inhibit = 1.0) {
  NestInteractionParams p;
  p.p_recruit = p_recruit;
  p.p_inhibit = p_inhibit;
  p.per_visit = true;
  p.p_leave = p_leave;
  p.fallback_steps = 10;
  return p;
}

/// Sort one frame as an uncommitted robot (no own source) and return the decision.
NestDecision sort(NestInteractions& nest, const SensorFrame& f, const NestInteractionParams& p,
                  Rng& rng, bool committed = false, const Belief& own = Belief{}) {
  std::vector<ReceivedMessage> out;
  return nest.sort(f, true, committed, own, Pose{}, p, rng, out);
}

}  // namespace

TEST_CASE("per visit: the message deciding at the dwell's end is one of the last nest step's, "
          "chosen uniformly (chi-square, 4 messages, fixed seed)",
          "[nest_interactions]") {
  // Robot 0 uncommitted in the nest; senders 1-4 answer with sources at x = 1, 2, 3, 4 m (the
  // adopted source names the message). P_rho = 1 and p_leave = 1: every dwell step decides.
  // A step before, sender 9 (x = 9 m) was heard: not of the last step, so never taken.
  Rng rng(2026);
  const int trials = 4000;
  int count[4] = {0, 0, 0, 0};
  for (int t = 0; t < trials; ++t) {
    NestInteractions nest;
    const NestInteractionParams p = per_visit(1.0);
    nest.begin_visit();
    CHECK(sort(nest, frame(1, GroundColour::kBlack, {swarm_test::source_answer(9, 9.0, 0.1)}), p,
               rng)
              .recruitment_draws == 0);  // no draw per message
    const NestDecision s = sort(nest,
                                frame(2, GroundColour::kBlack,
                                      {swarm_test::source_answer(1, 1.0, 0.1),
                                       swarm_test::source_answer(2, 2.0, 0.1),
                                       swarm_test::source_answer(3, 3.0, 0.1),
                                       swarm_test::source_answer(4, 4.0, 0.1)}),
                                p, rng);
    CHECK_FALSE(s.recruited);
    const NestDecision d = nest.dwell(false, Belief{}, p, rng);
    REQUIRE(d.dwell_over);
    REQUIRE(d.recruited);
    CHECK(d.messages == 4);
    CHECK(d.recruitment_draws == 1);
    const long x = std::lround(d.adopted.position.x());
    REQUIRE(x >= 1);
    REQUIRE(x <= 4);
    ++count[x - 1];
  }
  // Expected 1000 each; chi-square with 3 degrees of freedom below 16.27 (p = 0.001).
  double chi2 = 0.0;
  for (int c : count) chi2 += (c - 1000.0) * (c - 1000.0) / 1000.0;
  INFO(count[0] << " " << count[1] << " " << count[2] << " " << count[3]);
  CHECK(chi2 < 16.27);
}

TEST_CASE("per visit: with no message in the last nest step the last second's are used, older "
          "ones count no more",
          "[nest_interactions]") {
  Rng rng(5);
  const NestInteractionParams p = per_visit(1.0);
  {
    // Senders 1 and 2 heard at step 1, then 9 nest steps without a message: both still within
    // the last second (10 steps), one of the two recruits.
    NestInteractions nest;
    nest.begin_visit();
    sort(nest,
         frame(1, GroundColour::kBlack,
               {swarm_test::source_answer(1, 1.0, 0.1), swarm_test::source_answer(2, 2.0, 0.1)}),
         p, rng);
    for (Tick t = 2; t <= 10; ++t) sort(nest, frame(t, GroundColour::kBlack), p, rng);
    const NestDecision d = nest.dwell(false, Belief{}, p, rng);
    CHECK(d.dwell_over);
    CHECK(d.messages == 2);
    CHECK(d.recruited);
  }
  {
    // One more silent step: step 1 is 10 steps old, out of the window: nothing decides.
    NestInteractions nest;
    nest.begin_visit();
    sort(nest, frame(1, GroundColour::kBlack, {swarm_test::source_answer(1, 1.0, 0.1)}), p, rng);
    for (Tick t = 2; t <= 11; ++t) sort(nest, frame(t, GroundColour::kBlack), p, rng);
    const NestDecision d = nest.dwell(false, Belief{}, p, rng);
    CHECK(d.dwell_over);
    CHECK(d.messages == 0);
    CHECK_FALSE(d.recruited);
    CHECK(d.recruitment_draws == 0);
  }
  {
    // Messages heard before the visit began (crossing the nest earlier) do not count.
    NestInteractions nest;
    sort(nest, frame(1, GroundColour::kBlack, {swarm_test::source_answer(1, 1.0, 0.1)}), p, rng);
    nest.begin_visit();
    const NestDecision d = nest.dwell(false, Belief{}, p, rng);
    CHECK(d.messages == 0);
    CHECK_FALSE(d.recruited);
  }
}

TEST_CASE("per visit: a committed robot draws P_sigma once, only when the message is of the "
          "other source, the uncommitted P_rho once",
          "[nest_interactions]") {
  const Belief own{Vec2(2.5, 0.0), 1.0};
  // Committed to x = 2.5; two messages, one of the same source (x = 2.4), one of the other
  // (x = -2.5). P_sigma = 1: inhibited exactly when the other source's is picked, i.e. about
  // half of the dwells (binomial, 2000 trials, within 5 sd), with at most one draw each.
  Rng rng(11);
  const int trials = 2000;
  int inhibited = 0, draws = 0;
  for (int t = 0; t < trials; ++t) {
    NestInteractions nest;
    const NestInteractionParams p = per_visit(1.0);
    nest.begin_visit();
    sort(nest,
         frame(1, GroundColour::kBlack,
               {swarm_test::source_answer(3, 2.4, 0.1), swarm_test::source_answer(4, -2.5, 0.1)}),
         p, rng, true, own);
    const NestDecision d = nest.dwell(true, own, p, rng);
    CHECK(d.recruitment_draws == 0);
    CHECK(d.inhibition_draws <= 1);
    CHECK(d.inhibited == (d.inhibition_draws == 1));
    inhibited += d.inhibited;
    draws += d.inhibition_draws;
  }
  CHECK(std::abs(inhibited - 1000) <= 5 * std::sqrt(2000 * 0.25));
  CHECK(draws == inhibited);
  // P_rho = 0.3 over 4000 uncommitted dwells with one message: one draw each, 1200 expected.
  const NestInteractionParams p = per_visit(1.0, 0.3, 1.0);
  int recruited = 0;
  for (int t = 0; t < 4000; ++t) {
    NestInteractions nest;
    nest.begin_visit();
    sort(nest, frame(1, GroundColour::kBlack, {swarm_test::source_answer(3, 2.4, 0.1)}), p, rng);
    const NestDecision d = nest.dwell(false, Belief{}, p, rng);
    CHECK(d.recruitment_draws == 1);
    recruited += d.recruited;
  }
  CHECK(std::abs(recruited - 1200) <= 5 * std::sqrt(4000 * 0.3 * 0.7));
}

TEST_CASE("per visit: the dwell ends with p_leave per step (geometric, mean 1 / p_leave)",
          "[nest_interactions]") {
  // p_leave = 0.1: mean length 10 steps, variance (1 - p) / p^2 = 90; over 3000 dwells the mean
  // is within 5 sd (5 sqrt(90 / 3000) = 0.87) of 10. p_leave = 0: the dwell never ends.
  Rng rng(3);
  const NestInteractionParams p = per_visit(0.1);
  double total = 0.0;
  const int dwells = 3000;
  for (int t = 0; t < dwells; ++t) {
    NestInteractions nest;
    nest.begin_visit();
    int steps = 1;
    while (!nest.dwell(false, Belief{}, p, rng).dwell_over) ++steps;
    total += steps;
  }
  CHECK(std::abs(total / dwells - 10.0) <= 0.87);
  NestInteractions nest;
  for (int s = 0; s < 10000; ++s) REQUIRE_FALSE(nest.dwell(false, Belief{}, per_visit(0.0), rng).dwell_over);
}

namespace {

ControllerContext naming_context(nlohmann::json params) {
  ControllerContext c;
  c.robot_id = 0;
  c.spec = default_robot_spec(RobotKind::kEpuck);
  c.run_seed = 7;
  params["game"] = "none";
  params["blind_s"] = 0.0;
  if (!params.contains("p_go_home")) params["p_go_home"] = 1.0;
  c.params = std::move(params);
  c.true_nest = Vec2(0.0, 0.0);
  c.true_sources = {Vec2(2.5, 0.0), Vec2(-2.5, 0.0)};
  return c;
}

/// Steps an uncommitted nss_naming robot (nest known, p_go_home 1) home and into the nest:
/// explore -> to_nest (white), then in_nest on the nest's ground. Returns the next tick.
Tick into_nest(NssNamingController& c, Tick t = 1) {
  SensorFrame f = frame(t++, GroundColour::kWhite);
  f.has_true_pose = true;
  f.true_pose = Pose{1.0, 0.0, 0.0};  // 1 m from the nest: not yet reached
  c.step(f);
  REQUIRE(c.state() == NssNamingController::State::kToNest);
  c.step(frame(t++, GroundColour::kBlack));
  REQUIRE(c.state() == NssNamingController::State::kInNest);
  return t;
}

}  // namespace

TEST_CASE("nss_naming per_visit: no recruitment during the dwell, one at its end, none after "
          "in the same visit, per_message recruits in the first step",
          "[nest_interactions][nss_naming]") {
  using State = NssNamingController::State;
  {
    // p_leave 0: the dwell goes on however many committed robots are heard; off the nest's
    // ground the robot is still dwelling.
    NssNamingController c;
    c.init(naming_context({{"p_recruit", 1.0}, {"p_leave_nest", 0.0}}));
    Tick t = into_nest(c);
    for (int s = 0; s < 200; ++s) {
      c.step(frame(t++, s % 50 == 49 ? GroundColour::kWhite : GroundColour::kBlack,
                   {swarm_test::source_answer(5, 2.5, 0.1)}));
      REQUIRE(c.state() == State::kInNest);
      REQUIRE_FALSE(c.committed());
    }
  }
  {
    // p_leave 1: the first dwell step ends it with one recruitment (P_rho = 1); the robot
    // leaves for the source, and answers of the other source heard while it crosses the
    // nest's ground (P_sigma = 1) change nothing until a later visit.
    NssNamingController c;
    c.init(naming_context({{"p_recruit", 1.0}, {"p_inhibit", 1.0}, {"p_leave_nest", 1.0}}));
    Tick t = into_nest(c);
    c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(5, 2.5, 0.1)}));
    CHECK(c.committed());
    CHECK(c.recruitments() == 1);
    CHECK(c.state() == State::kToSource);
    for (int s = 0; s < 20; ++s) {
      c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(6, -2.5, 0.1)}));
      CHECK(c.committed());
    }
    CHECK(c.inhibitions() == 0);
  }
  {
    // per_message: the first step in the nest with a committed neighbour recruits (P_rho = 1).
    NssNamingController c;
    c.init(naming_context({{"p_recruit", 1.0}, {"nest_interaction", "per_message"}}));
    Tick t = into_nest(c);
    c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(5, 2.5, 0.1)}));
    CHECK(c.committed());
    CHECK(c.state() == State::kInNest);  // still in the nest, still drawing
  }
}

TEST_CASE("nss_naming per_visit: an inhibited robot leaves to explore and is not recruited "
          "before a later visit, per_message recruits it again in the nest",
          "[nest_interactions][nss_naming]") {
  using State = NssNamingController::State;
  for (const char* mode : {"per_visit", "per_message"}) {
    INFO(mode);
    const bool visit = std::string(mode) == "per_visit";
    NssNamingController c;
    c.init(naming_context({{"p_recruit", 1.0},
                           {"p_inhibit", 1.0},
                           {"p_leave_nest", 1.0},
                           {"p_go_home", 0.0},
                           {"nest_interaction", mode}}));
    // Committed by discovery: robot 1 m from the nest, on a source (grey, stored at the
    // odometric origin), then off it: to_nest; then on the nest: in_nest.
    SensorFrame f = frame(1, GroundColour::kGrey);
    f.has_true_pose = true;
    f.true_pose = Pose{1.0, 0.0, 0.0};
    c.step(f);
    REQUIRE(c.committed());
    c.step(frame(2, GroundColour::kWhite));
    REQUIRE(c.state() == State::kToNest);
    c.step(frame(3, GroundColour::kBlack));
    REQUIRE(c.state() == State::kInNest);
    Tick t = 4;
    // The other source (x = -2.5, 2.5 m from its own at the origin), P_sigma = 1.
    c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(6, -2.5, 0.1)}));
    CHECK_FALSE(c.committed());
    CHECK(c.inhibitions() == 1);
    if (!visit) {
      // per_message: still in the nest, recruited at once by a committed neighbour.
      CHECK(c.state() == State::kInNest);
      c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(7, 2.5, 0.1)}));
      CHECK(c.committed());
      continue;
    }
    // per_visit: the dwell ended (p_leave 1) with the inhibition: it explores.
    CHECK(c.state() == State::kExplore);
    // Still on the nest's ground, a committed neighbour heard: no recruitment (not a visit).
    for (int s = 0; s < 20; ++s) {
      c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(7, 2.5, 0.1)}));
      CHECK_FALSE(c.committed());
      CHECK(c.state() == State::kExplore);
    }
  }
}

TEST_CASE("nss_foraging per_visit: the same dwell and one decision, per_message stays the default",
          "[nest_interactions][nss]") {
  NssForagingController d;
  CHECK(d.default_params()["nest_interaction"] == "per_message");
  CHECK(d.default_params()["p_leave_nest"] == 0.009);
  NssNamingController n;
  CHECK(n.default_params()["nest_interaction"] == "per_visit");

  using State = NssForagingController::State;
  ControllerContext ctx;
  ctx.robot_id = 0;
  ctx.spec = default_robot_spec(RobotKind::kMarxbot);
  ctx.run_seed = 9;
  ctx.true_nest = Vec2(0.0, 0.0);
  ctx.true_sources = {Vec2(6.0, 0.0), Vec2(-6.0, 0.0)};
  ctx.params = {{"nest_interaction", "per_visit"}, {"p_recruit", 1.0}, {"p_inhibit", 1.0},
                {"p_leave_nest", 1.0}, {"p_go_home", 1.0}, {"p_abandon", 0.0}};
  NssForagingController c;
  c.init(ctx);
  // Onto the nest's ground: the nest is known at once and the explorer heads home (P_G = 1):
  // in_nest, the dwell starts. Its first step (p_leave 1) recruits it once, and it leaves.
  Tick t = 1;
  c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(5, 6.0, 0.1)}));
  CHECK_FALSE(c.committed());  // not yet: the decision is the dwell's
  REQUIRE(c.state() == State::kInNest);
  c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(5, 6.0, 0.1)}));
  CHECK(c.committed());
  CHECK(c.state() == State::kToSource);
  c.step(frame(t++, GroundColour::kBlack, {swarm_test::source_answer(6, -6.0, 0.1)}));
  CHECK(c.committed());  // P_I = 1 would inhibit it per message: no draw after the visit
  // per_message (the default): recruited in its first step on the nest's ground.
  ctx.params["nest_interaction"] = "per_message";
  NssForagingController m;
  m.init(ctx);
  m.step(frame(1, GroundColour::kBlack, {swarm_test::source_answer(5, 6.0, 0.1)}));
  CHECK(m.committed());
}
