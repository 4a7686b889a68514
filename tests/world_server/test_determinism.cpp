// The in-process runner is deterministic: same seed, same trajectory hash, whatever the threads.
#include <catch2/catch.hpp>

#include "swarm/world/simulation.h"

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
