// The world server's own stalls (swarm/server/stall_watch.h), without processes.
#include <catch2/catch.hpp>

#include "swarm/server/stall_watch.h"

using swarm::StallWatch;
using namespace std::chrono_literals;

TEST_CASE("a step of the world's own work past the limit is reported once, and its end too") {
  StallWatch w(500ms);
  const StallWatch::Clock::time_point t0{};
  CHECK_FALSE(w.check(t0 + 1h));  // nothing to watch before the first tick
  w.enter(12, "writing the frames", false, t0);
  CHECK_FALSE(w.check(t0 + 500ms));
  const auto stuck = w.check(t0 + 1s);
  REQUIRE(stuck);
  CHECK(*stuck == "tick 12: the world has been stuck for 1.0 s writing the frames");
  CHECK_FALSE(w.check(t0 + 2s));  // said once
  CHECK(w.stalls() == 0);
  w.enter(12, "waiting for the commands", true, t0 + 3400ms);
  const auto resumed = w.check(t0 + 3500ms);
  REQUIRE(resumed);
  CHECK(*resumed == "tick 12: resumed after 3.4 s writing the frames");
  CHECK(w.stalls() == 1);
  CHECK_FALSE(w.check(t0 + 3600ms));
}

TEST_CASE("a long wait for other processes is no stall of the world") {
  StallWatch w(500ms);
  const StallWatch::Clock::time_point t0{};
  w.enter(3, "waiting for the commands", true, t0);
  CHECK_FALSE(w.check(t0 + 10s));
  w.enter(3, "stepping the physics", false, t0 + 10s);
  CHECK_FALSE(w.check(t0 + 10s + 100ms));  // a normal step
  w.enter(4, "writing the frames", false, t0 + 10s + 120ms);
  CHECK_FALSE(w.check(t0 + 10s + 200ms));
  CHECK(w.stalls() == 0);
}
