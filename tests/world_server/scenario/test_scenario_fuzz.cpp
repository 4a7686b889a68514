// Malformed scenarios, generated and hand-picked: each is refused as a scenario problem (every
// issue with a message) or runs to a finite summary; none aborts, hangs or writes NaN. And
// malformed experiment files, planned by `swarm experiment --dry-run` in bounded memory
// (RLIMIT_AS): each is refused by file and line or planned.
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli.h"
#include "support/files.h"
#include "support/limited_run.h"
#include "swarm/robot/random.h"
#include "swarm/run/simulation.h"
#include "swarm/scenario/scenario.h"

using namespace swarm;

namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream ss(text);
  for (std::string line; std::getline(ss, line);) lines.push_back(line);
  return lines;
}

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

std::size_t pick(Rng& rng, std::size_t n) {
  return std::min(n - 1, static_cast<std::size_t>(uniform01(rng) * static_cast<double>(n)));
}

const std::vector<std::string> kBadValues = {
    "1e300", "-1e300", "1e-300", ".nan", ".inf", "-.inf", "-0", "[1, 2]", "{a: 1}", "\"text\"",
    "~", "-5", "99999999999999999999", "0x10", "true", "''", "[]", "{}", "1e-9", "123456789",
    "[.nan, 1]", "[1e300, 0]", "!!binary AAAA", "*undefined_alias", "&a [1]", "- x"};

// One mutation of `text`, drawn from `rng`.
std::string mutate(const std::string& text, Rng& rng) {
  std::vector<std::string> lines = lines_of(text);
  switch (pick(rng, 7)) {
    case 0:  // truncated anywhere
      return text.substr(0, pick(rng, text.size()));
    case 1: {  // a value replaced by a bad one
      const std::size_t i = pick(rng, lines.size());
      const auto colon = lines[i].find(": ");
      if (colon != std::string::npos) {
        lines[i] = lines[i].substr(0, colon + 2) + kBadValues[pick(rng, kBadValues.size())];
      }
      return join(lines);
    }
    case 2: {  // garbage bytes, NUL and invalid UTF-8 included
      std::string out = text;
      const std::size_t at = pick(rng, out.size());
      std::string junk;
      for (int k = 0; k < 1 + static_cast<int>(pick(rng, 12)); ++k) {
        junk += static_cast<char>(pick(rng, 256));
      }
      return out.insert(at, junk);
    }
    case 3: {  // a key that is a list or a map, at some line's indentation
      const std::size_t i = pick(rng, lines.size());
      const std::string indent = lines[i].substr(0, lines[i].find_first_not_of(' '));
      lines.insert(lines.begin() + static_cast<long>(i),
                   indent + (pick(rng, 2) ? "[a, b]: 1" : "{k: 1}: 2"));
      return join(lines);
    }
    case 4: {  // a line repeated (duplicate key) or removed
      const std::size_t i = pick(rng, lines.size());
      if (pick(rng, 2)) {
        lines.insert(lines.begin() + static_cast<long>(i), lines[i]);
      } else {
        lines.erase(lines.begin() + static_cast<long>(i));
      }
      return join(lines);
    }
    case 5: {  // a line's indentation changed
      const std::size_t i = pick(rng, lines.size());
      lines[i] = std::string(pick(rng, 7), ' ') + lines[i];
      return join(lines);
    }
    default: {  // two mutations
      return mutate(mutate(text, rng), rng);
    }
  }
}

// Parses `text`; a refusal must list problems with messages, a success must run (at most 2 s of
// simulated time, at most 2000 robots) to a finite summary. Returns true when it was refused.
bool refused_or_runs(const std::string& text) {
  Scenario sc;
  try {
    sc = parse_scenario(text, "fuzz");
  } catch (const ScenarioError& e) {
    REQUIRE_FALSE(e.issues().empty());
    for (const auto& issue : e.issues()) CHECK_FALSE(issue.message.empty());
    return true;
  }
  // It loads back to itself.
  CHECK(to_yaml(parse_scenario(to_yaml(sc), "resolved")) == to_yaml(sc));
  if (sc.robots.count > 2000) return false;
  sc.duration_s = std::min(sc.duration_s, 2.0);
  const auto start = std::chrono::steady_clock::now();
  const nlohmann::json s = run_in_process(sc, RunOptions{});
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(30));
  CHECK(std::isfinite(s["distance_total_m"].get<double>()));
  return false;
}

const std::string kBases[] = {
    swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml"),
    swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/scenarios/study1/items_two_sources.yaml"),
    swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/scenarios/study1/two_sources_SL.yaml"),
};

}  // namespace

TEST_CASE("several hundred generated malformed scenarios are refused or run to a finite summary",
          "[scenario][fuzz]") {
  Rng rng(stream_seed(2026, 12, RandomPurpose::kScenario));
  int refused = 0, ran = 0;
  for (int k = 0; k < 600; ++k) {
    const std::string text = mutate(kBases[k % 3], rng);
    INFO("case " << k << ":\n" << text);
    (refused_or_runs(text) ? refused : ran)++;
  }
  // Both outcomes occur (a generator that only breaks, or never breaks, tests little).
  CHECK(refused > 100);
  CHECK(ran > 20);
}

TEST_CASE("a list or a map as a key is a scenario problem with its line, not an abort",
          "[scenario][fuzz]") {
  for (const char* text : {"seed: 1\n[a, b]: 1\n", "seed: 1\n{a: 1}: 2\n", "robots:\n  [x]: 1\n",
                           "controller:\n  name: random_walk\n  params:\n    [x]: 1\n"}) {
    INFO(text);
    try {
      parse_scenario(text, "keys");
      FAIL("accepted");
    } catch (const ScenarioError& e) {
      REQUIRE(e.issues().size() == 1);
      CHECK(e.issues()[0].line >= 2);
      CHECK_THAT(e.issues()[0].message, Catch::Contains("a key must be a plain name"));
    }
  }
}

TEST_CASE("huge, tiny and overflowing values are refused by name before a run", "[scenario][fuzz]") {
  const std::string rw = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  for (const char* set : {"arena.radius_m=1e300", "robots.mass_kg=1e300", "robots.max_speed_mps=1e300",
                          "robots.radius_m=1e-9", "robots.wheel_base_m=1e-12", "dt_s=1e-300",
                          "duration_s=1e12", "robots.count=5000", "nest.center=[1e300, 0]",
                          "sources[0].distance_m=1e300", "clock.step_deadline_s=1e300"}) {
    INFO(set);
    const std::string key = std::string(set).substr(0, std::string(set).find('='));
    try {
      load_scenario(rw, {set});
      FAIL("accepted");
    } catch (const ScenarioError& e) {
      REQUIRE_FALSE(e.issues().empty());
      CHECK(e.issues()[0].file == "--set");
      CHECK(e.issues()[0].key_path.find(key == "dt_s" || key == "duration_s"
                                            ? key
                                            : key.substr(0, key.find('['))) == 0);
    }
  }
}

TEST_CASE("swarm check and swarm run exit 2 on malformed scenarios and write nothing",
          "[scenario][fuzz][cli]") {
  swarm_test::TempDir dir;
  Rng rng(stream_seed(7, 7, RandomPurpose::kScenario));
  int refused = 0;
  for (int k = 0; k < 40 && refused < 12; ++k) {
    const std::string text = mutate(kBases[0], rng);
    try {
      parse_scenario(text, "probe");
      continue;  // this one is valid: the in-process test covers it
    } catch (const ScenarioError&) {
    }
    ++refused;
    const auto file = dir.write("m" + std::to_string(k) + ".yaml", text);
    const auto out = dir.path / ("out" + std::to_string(k));
    INFO(text);
    CHECK(swarm_test::swarm("check " + file).code == 2);
    CHECK(swarm_test::swarm("run " + file + " --out " + out.string()).code == 2);
    CHECK_FALSE(std::filesystem::exists(out));
  }
  CHECK(refused >= 10);
}

// ---- Experiment files ------------------------------------------------------------------------

namespace {

// A shipped experiment file, its scenarios named by absolute paths (the mutants live elsewhere).
std::string shipped_experiment(const std::string& name) {
  std::string text = swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/experiments/" + name);
  const std::string rel = "../../scenarios/";
  const std::string abs = std::string(SWARM_SOURCE_DIR) + "/scenarios/";
  for (auto at = text.find(rel); at != std::string::npos; at = text.find(rel, at + abs.size())) {
    text.replace(at, rel.size(), abs);
  }
  return text;
}

// The address space a `swarm experiment --dry-run` child may take: far more than any plan
// needs, far less than the gigabytes an unbounded expansion asked for.
constexpr std::size_t kExperimentMemory = std::size_t{1} << 30;

// `swarm experiment FILE --dry-run --quick` in bounded memory: planned (exit 0, "N runs") or
// refused naming the file (exit 2); never killed, never another error, nothing written.
// Returns true when it was refused.
bool refused_or_planned(const swarm_test::TempDir& dir, const std::string& text, int k) {
  const std::string file = dir.write("x" + std::to_string(k) + ".yaml", text);
  const auto out = dir.path / ("out" + std::to_string(k));
  const swarm_test::Result r = swarm_test::swarm_limited(
      {"experiment", file, "--out", out.string(), "--dry-run", "--quick"}, kExperimentMemory);
  INFO(r.output.substr(0, 4000));
  CHECK((r.code == 0 || r.code == 2));
  CHECK_FALSE(std::filesystem::exists(out));
  if (r.code == 2) {
    CHECK_THAT(r.output, Catch::Contains(file));
    CHECK_THAT(r.output, !Catch::Contains("bad conversion"));
    CHECK_THAT(r.output, !Catch::Contains("bad_alloc"));
  } else {
    CHECK_THAT(r.output, Catch::EndsWith(" runs\n"));
  }
  return r.code == 2;
}

}  // namespace

TEST_CASE(
    "generated malformed experiment files are refused by file and line or planned, in "
    "bounded memory",
    "[experiment][fuzz]") {
  const std::string bases[] = {
      shipped_experiment("study1/two_sources.yaml"), shipped_experiment("study1/density.yaml"),
      shipped_experiment("study2/two_sources.yaml"), shipped_experiment("study3/naming.yaml")};
  swarm_test::TempDir dir;
  Rng rng(stream_seed(2027, 3, RandomPurpose::kScenario));
  int refused = 0, planned = 0;
  for (int k = 0; k < 300; ++k) {
    const std::string text = mutate(bases[k % 4], rng);
    INFO("case " << k << ":\n" << text);
    (refused_or_planned(dir, text, k) ? refused : planned)++;
  }
  std::printf("experiment files: %d refused, %d planned\n", refused, planned);
  // Both outcomes occur (a generator that only breaks, or never breaks, tests little).
  CHECK(refused > 60);
  CHECK(planned > 30);
}

TEST_CASE(
    "experiment files built to take the machine are refused by file and line in bounded "
    "memory",
    "[experiment][fuzz][limits]") {
  swarm_test::TempDir dir;
  const std::string head =
      "scenario: " + std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml\n";
  std::string thousand = "[";
  for (int i = 0; i < 1000; ++i) thousand += (i ? "," : "") + std::to_string(i);
  thousand += "]";
  // Aliases: each level ten of the one before, 10^9 entries written out as one --set value.
  std::string laughs = "set:\n  robots.placement.poses: &l0 [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n";
  for (int level = 1; level <= 9; ++level) {
    const std::string prev = "*l" + std::to_string(level - 1);
    laughs += "  $l" + std::to_string(level) + ": &l" + std::to_string(level) + " [";
    for (int i = 0; i < 10; ++i) laughs += (i ? ", " : "") + prev;
    laughs += "]\n";
  }
  std::string laughs_grid = "grid:\n  $l0: &g0 [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n";
  for (int level = 1; level <= 8; ++level) {
    laughs_grid += "  $l" + std::to_string(level) + ": [&g" + std::to_string(level) + " [";
    for (int i = 0; i < 10; ++i)
      laughs_grid += (i ? ", " : "") + ("*g" + std::to_string(level - 1));
    laughs_grid += "]]\n";
  }
  const std::string deep = "set:\n  robots.count: " + std::string(100000, '[') + "\n";
  struct Case {
    std::string text;
    std::string says;
  };
  const std::vector<Case> cases = {
      {head + "grid:\n  $a: " + thousand + "\n  $b: " + thousand + "\n  $c: " + thousand + "\n",
       ":2: the experiment expands to"},
      {head + "replications: 100000\ngrid:\n  $a: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n",
       ":3: the experiment expands to 1 condition x 10 grid points x 100000 replications"},
      {head + "replications: 1000000\n", ":2: replications: expected an integer from 1 to 100000"},
      {head + laughs, "expand to more than 1000000 entries"},
      {head + laughs_grid, "expand to more than 1000000 entries"},
      {head + deep, "not valid YAML"},
      {head + "grid:\n  robots.count: [" + std::string(1 << 20, '1') + "]\n", "more than the"},
  };
  for (const Case& c : cases) {
    const std::string file = dir.write("bomb.yaml", c.text);
    INFO(c.text.substr(0, 600));
    const auto out = dir.path / "out";
    const swarm_test::Result r = swarm_test::swarm_limited(
        {"experiment", file, "--out", out.string(), "--dry-run"}, kExperimentMemory);
    INFO(r.output.substr(0, 4000));
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Catch::Contains(file));
    CHECK_THAT(r.output, Catch::Contains(c.says));
    CHECK_FALSE(std::filesystem::exists(out));
  }
}
