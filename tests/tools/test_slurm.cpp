// A real Slurm runs an emitted job array: deploy/local_slurm.sh starts munged, slurmctld and
// slurmd on this machine (files in a directory of the test's), sbatch submits
// DIR/slurm_array.sh, and the merged results.csv is the one a local sweep writes. Then one
// task is resubmitted, as the merge says, to finish a run that went missing. Reported skipped
// (exit 77, saying why) only where Slurm cannot start: not root, packages missing.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <string>

#include "support/cli.h"
#include "support/files.h"
#include "support/sweep.h"

namespace fs = std::filesystem;

namespace {

using swarm_test::Result;
using swarm_test::shell;
using swarm_test::swarm;
using swarm_test::TempDir;

const std::string kScript = std::string(SWARM_SOURCE_DIR) + "/deploy/local_slurm.sh";

// The cluster of one test: started in the constructor, stopped (every daemon it started, by
// pid, and its directory removed) in the destructor, whatever the test did.
struct LocalSlurm {
  fs::path dir;
  bool up = false;
  explicit LocalSlurm(const fs::path& where) : dir(where) {
    const Result r = shell(kScript + " start " + dir.string());
    INFO(r.output);
    REQUIRE(r.code == 0);
    up = true;
  }
  ~LocalSlurm() {
    if (up) shell(kScript + " stop " + dir.string());
  }
  // A Slurm client command against this cluster.
  Result run(const std::string& command) const {
    return shell("SLURM_CONF=" + (dir / "slurm.conf").string() + " " + command);
  }
};

}  // namespace

TEST_CASE("a Slurm job array emitted by swarm experiment merges into the local sweep's "
          "results.csv",
          "[sweep][slurm]") {
  if (const Result can = shell(kScript + " check"); can.code == 77) {
    std::cout << "skipped: " << can.output;
    std::exit(77);
  }
  TempDir tmp;
  const std::string file = tmp.write("e.yaml", swarm_test::small_sweep_text());
  const fs::path local = tmp.path / "local";
  Result r = swarm("experiment " + file + " --out " + local.string() + " --jobs 2");
  INFO(r.output);
  REQUIRE(r.code == 0);

  const fs::path out = tmp.path / "cluster";
  r = swarm("experiment " + file + " --out " + out.string() + " --emit slurm --chunks 3");
  INFO(r.output);
  REQUIRE(r.code == 0);
  const std::string script = (out / "slurm_array.sh").string();

  {
    const LocalSlurm slurm(tmp.path / "slurm");
    // --wait: sbatch returns when every task has ended, with the highest exit code of them.
    r = slurm.run("sbatch --wait --parsable " + script);
    INFO(r.output);
    REQUIRE(r.code == 0);
    std::smatch m;
    REQUIRE(std::regex_search(r.output, m, std::regex("^([0-9]+)", std::regex::multiline)));
    const std::string job = m[1];
    // Each of the three array tasks ran under Slurm and did its chunk of two runs.
    for (int k = 0; k < 3; ++k) {
      const fs::path log = out / "logs" / ("slurm-" + job + "_" + std::to_string(k) + ".out");
      REQUIRE(fs::exists(log));
      const std::string text = swarm_test::slurp(log);
      INFO(log << ":\n" << text);
      CHECK_THAT(text, Catch::Contains("(--only " + std::to_string(k) + "/3): 2 runs: 2 ok"));
    }
    const Result merged = swarm("experiment " + out.string() + " --merge");
    INFO(merged.output);
    REQUIRE(merged.code == 0);
    swarm_test::check_same_results(local, out, 6);

    // A run goes missing (say its node died); the merge names the task to resubmit.
    fs::remove_all(out / "runs" / "c001-r0001");
    const Result partial = swarm("experiment " + out.string() + " --merge");
    INFO(partial.output);
    CHECK(partial.code == 1);
    const std::string resubmit = "sbatch --array=1 " + script;  // run index 4: chunk 4 mod 3
    REQUIRE_THAT(partial.output, Catch::Contains(resubmit));
    const auto kept = fs::last_write_time(out / "runs" / "c000-r0001" / "summary.json");
    r = slurm.run(resubmit.substr(0, 7) + "--wait " + resubmit.substr(7));
    INFO(r.output);
    REQUIRE(r.code == 0);
    // Task 1 ran its chunk again: one run redone, the other left as it was.
    CHECK(fs::last_write_time(out / "runs" / "c000-r0001" / "summary.json") == kept);
    const Result full = swarm("experiment " + out.string() + " --merge");
    INFO(full.output);
    REQUIRE(full.code == 0);
    swarm_test::check_same_results(local, out, 6);
  }
  // The cluster's directory is gone with its daemons.
  CHECK_FALSE(fs::exists(tmp.path / "slurm"));
}
