#pragma once
// Deterministic random streams seeded from (run seed, robot id, purpose), never from time.

#include <cstdint>
#include <random>

namespace swarm {

/// What a random stream is used for; each purpose gets an independent stream.
enum class RandomPurpose : std::uint64_t {
  kController = 1,
  kWheelNoise = 2,
  kPlacement = 3,
  kComm = 4,
  kItems = 5,
  kScenario = 6,
};

/// SplitMix64 finaliser: a bijective 64-bit mix.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Seed for the stream of (run seed, robot id, purpose, extra); extra is e.g. a tick.
constexpr std::uint64_t stream_seed(std::uint64_t run_seed, std::uint64_t robot_id,
                                    RandomPurpose purpose, std::uint64_t extra = 0) {
  return mix64(mix64(mix64(mix64(run_seed) ^ robot_id) ^ static_cast<std::uint64_t>(purpose)) ^
               extra);
}

/// The generator used for every random draw in swarmsim.
using Rng = std::mt19937_64;

/// Uniform double in [0, 1) from `rng`, identical on every platform (53 random bits).
inline double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace swarm
