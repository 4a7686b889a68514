// DDS Security (deploy/make_security.sh, --security DIR): a secured run is the same run, and
// participants without valid credentials, or with another robot's, get nothing through. Each
// test makes its own credentials in its temporary directory (keys are never committed) and runs
// on a DDS domain of its own (49, 50), loopback only.
#include <signal.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "support/processes.h"

using namespace swarm_test;

namespace {

// Runs deploy/make_security.sh DIR N; DIR.
std::string make_credentials(const Processes& p, const std::string& name, int n) {
  const std::string dir = (p.dir() / name).string();
  const std::string cmd = std::string(SWARM_SOURCE_DIR) + "/deploy/make_security.sh " + dir + " " +
                          std::to_string(n) + " >/dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  return dir;
}

}  // namespace

TEST_CASE("a secured launch gives the trajectory of swarm run", "[distributed][security]") {
  Processes p(49);
  const std::string sc = p.write("secured.yaml", small_scenario(3, 10.0));
  const std::string creds = make_credentials(p, "credentials", 3);
  const fs::path in_process = p.run_in_process(sc);
  const fs::path out = p.launch(sc, "--security " + creds);
  const auto s = read_json(out / "summary.json");
  CHECK(s["ticks"] == 100);
  CHECK(s["robots_lost"].empty());
  CHECK(s["robots_rejoined"].empty());
  CHECK(s["missed_commands"] == 0);
  CHECK(s["trajectory_hash"] == read_json(in_process / "summary.json")["trajectory_hash"]);
  // Every process ran secured: the world used one command topic per robot.
  CHECK(slurp(out / "logs" / "world_server.log").find("DDS Security") != std::string::npos);
}

TEST_CASE("a secured launch without every participant's credentials starts nothing",
          "[distributed][security]") {
  Processes p(49);
  const std::string sc = p.write("four.yaml", small_scenario(4, 5.0));
  const std::string creds = make_credentials(p, "credentials", 3);  // agents 0..2 only
  const std::string err = (p.dir() / "launch.err").string();
  const int rc = std::system((bin("swarm") + " launch " + sc + " --security " + creds +
                              " --domain 49 --out " + (p.dir() / "launched").string() + " 2>" + err)
                                 .c_str());
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK(slurp(err).find("agent_3.pem") != std::string::npos);
  CHECK_FALSE(fs::exists(p.dir() / "launched" / "logs"));
}

TEST_CASE(
    "in a secured run, participants without valid credentials or with another robot's get "
    "nothing through, and the run is unchanged",
    "[distributed][security]") {
  Processes p(50);
  const std::string sc = p.write("intruders.yaml", small_scenario(4, 20.0));
  const std::string creds = make_credentials(p, "credentials", 6);
  // Another CA's, with our world's certificate (public) to find its discovery server by.
  const std::string foreign = make_credentials(p, "foreign", 1);
  fs::copy(fs::path(creds) / "world.pem", fs::path(foreign) / "world.pem",
           fs::copy_options::overwrite_existing);
  // Robot 5's credentials under robot 3's file names (what a thief would do).
  const fs::path stolen = p.dir() / "stolen";
  fs::create_directory(stolen);
  for (const char* f : {"ca.pem", "world.pem", "governance.p7s"})
    fs::copy(fs::path(creds) / f, stolen / f);
  fs::copy(fs::path(creds) / "agent_5.pem", stolen / "agent_3.pem");
  fs::copy(fs::path(creds) / "agent_5.key", stolen / "agent_3.key");
  fs::copy(fs::path(creds) / "permissions_agent_5.p7s", stolen / "permissions_agent_3.p7s");
  const fs::path in_process = p.run_in_process(sc);

  p.start_world(sc, {"--security", creds});
  p.start_bridge({"--security", creds});
  const auto impostor = [&](const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), bin("impostor"));
    args.insert(args.end(), {"--domain", p.domain(), "--seconds", "120"});
    return p.start(name, args);
  };
  // No credentials at all (announcing itself to the world as secured processes do); another
  // CA's; robot 1's, asking to join as robot 3 and sending robot 3's commands on robot 1's
  // command topic.
  const pid_t plain = impostor("plain", {"--robot", "2", "--announce-to-world"});
  const pid_t alien =
      impostor("alien", {"--robot", "1", "--security", foreign, "--identity", "agent_0"});
  const pid_t thief =
      impostor("thief", {"--robot", "3", "--security", creds, "--identity", "agent_1", "--join"});
  // A robot agent with robot 5's credentials started as robot 3: its own permissions refuse it
  // robot 3's topics, and it says so.
  const pid_t agent5as3 = p.start_agent(3, {"--security", stolen.string()});
  CHECK(p.wait(agent5as3, 60) == 1);
  CHECK(slurp(p.dir() / "agent3-1.log").find("not allowed by the permissions") !=
        std::string::npos);
  // The world ignores the thief's join once it has waited long enough for a writer on robot 3's
  // command topic from it.
  REQUIRE(p.wait_for_log("ignored a join for robot 3", 60));
  for (int r = 0; r < 4; ++r) p.start_agent(r, {"--security", creds});
  REQUIRE(p.wait_world(180) == 0);
  for (const pid_t pid : {plain, alien, thief}) {
    kill(pid, SIGTERM);
    p.wait(pid, 10);
  }
  const auto s = p.summary();
  INFO(s.dump());
  CHECK(s["trajectory_hash"] == read_json(in_process / "summary.json")["trajectory_hash"]);
  CHECK(s["robots_lost"].empty());
  CHECK(s["robots_rejoined"].empty());
  CHECK(s["missed_commands"] == 0);
  CHECK(s["rejected_samples"].value("unauthorised_join", 0) >= 1);
  CHECK(s["rejected_samples"].value("wrong_command_topic", 0) >= 1);
  CHECK(s["rejected_samples"].value("impostor", 0) == 0);  // nothing came that far
  // The participants without valid credentials matched nothing: no frame, no command sent.
  for (const char* name : {"plain", "alien"}) {
    const std::string out = slurp(p.dir() / (std::string(name) + ".out"));
    INFO(name << ": " << out);
    CHECK(out.find("heard world session") == std::string::npos);  // not even the configuration
    CHECK(out.find("frame reader matched") == std::string::npos);
    CHECK(out.find("sent 0 commands") != std::string::npos);
  }
  // The thief's permissions refused it robot 3's topics.
  CHECK(
      slurp(p.dir() / "thief.out").find("refused: cannot create a DDS writer on swarm/command/3") !=
      std::string::npos);
}
