// The in-process runner is deterministic: same seed, same trajectory hash, whatever the threads.
#include <catch2/catch.hpp>

#include "swarm/robot/random.h"
#include "swarm/run/simulation.h"

using namespace swarm;

namespace {
std::string hash_of(std::uint64_t seed, int threads, const std::string& extra = "") {
  const Scenario sc = parse_scenario(
      // Enough robots that 2 and 3 threads really split sensing and control between them.
      "duration_s: 8\nrobots: {count: 600, placement: {radius_m: 9}}\n"
      "arena: {shape: circle, radius_m: 9.5}\n"
      "comm: {collisions: probabilistic, drop_probability: 0.1}\n" + extra,
      "determinism", {"seed=" + std::to_string(seed)});
  RunOptions opt;
  opt.threads = threads;
  return run_in_process(sc, opt)["trajectory_hash"].get<std::string>();
}
}  // namespace

TEST_CASE("the same seed gives the same trajectory hash with 1 and 2 threads", "[determinism]") {
  const std::string one = hash_of(5, 1);
  REQUIRE(one.size() == 16);
  REQUIRE(hash_of(5, 2) == one);
  REQUIRE(hash_of(5, 3) == one);
  REQUIRE(hash_of(5, 1) == one);
}

TEST_CASE("two seeds give different trajectory hashes", "[determinism]") {
  REQUIRE(hash_of(5, 2) != hash_of(6, 2));
}

TEST_CASE("the trajectory hash does not depend on thread count with other physics settings",
          "[determinism]") {
  const std::string extra = "physics: {substeps: 5}\n";
  REQUIRE(hash_of(11, 1, extra) == hash_of(11, 2, extra));
}

namespace {
// A short run that draws from every Gaussian stream: wheel noise, item placement around the
// source centres, range and bearing noise of the comm model.
const char* kNoisyRun =
    "seed: 3\nduration_s: 10\n"
    "robots: {count: 20, kind: marxbot, wheel_noise: true, placement: {radius_m: 3}}\n"
    "arena: {shape: circle, radius_m: 5}\n"
    "sources: [{type: items, distance_m: 2.5, angle_rad: 1.0, max_items: 12, spread_sigma_m: "
    "0.4}]\n"
    "controller: {name: social_odometry_items}\n"
    "comm: {range_noise_sigma_m: 0.02, bearing_noise_sigma_rad: 0.05}\n";
}  // namespace

TEST_CASE("a short noisy run has the pinned trajectory hash", "[determinism][pinned]") {
  // Pinned on purpose: a change that alters trajectories (a sampler, a sensor, the physics set-up)
  // changes this hash and must say so in its commit. Every Gaussian draw uses normal01, which
  // gives the same numbers on every standard library (std::normal_distribution does not).
  const Scenario sc = parse_scenario(kNoisyRun, "noisy");
  const nlohmann::json s = run_in_process(sc, RunOptions{});
  CHECK(s["items_grabbed"][0].get<int>() >= 0);
  CHECK(s["messages_delivered"].get<int>() > 0);
  CHECK(s["trajectory_hash"] == "070f997fef66401c");
}

TEST_CASE("the portable normal sampler gives the same numbers everywhere", "[determinism][pinned]") {
  Rng rng(stream_seed(1, 2, RandomPurpose::kWheelNoise));
  const double expected[] = {-0.65632307265540135, -0.62849811124993837, 0.97146054151342287,
                             0.40435617826346959};
  for (double e : expected) CHECK(normal01(rng) == Approx(e).margin(1e-15));
  // Moments over many draws: mean 0, variance 1.
  double sum = 0, sq = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = normal01(rng);
    sum += x;
    sq += x * x;
  }
  CHECK(sum / n == Approx(0.0).margin(0.01));
  CHECK(sq / n == Approx(1.0).margin(0.01));
}
