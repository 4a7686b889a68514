// swarm launch --hosts over two hosts: network namespaces of our own (tests/support/two_hosts.h)
// whose link delays every packet by 20 ms and drops 10 % of them, both ways. The lockstep run
// must be swarm run's, to the bit. Needs root; without it the test is reported skipped (77).
#include <catch2/catch.hpp>
#include <string>

#include "support/cli.h"
#include "support/processes.h"
#include "support/two_hosts.h"

using namespace swarm_test;

namespace {

// A prefix or a command as a YAML flow list of quoted words.
std::string yaml_words(const std::vector<std::string>& words) {
  std::string out = "[";
  for (const auto& w : words) {
    std::string q;
    for (char c : w) q += c == '"' || c == '\\' ? std::string("\\") + c : std::string(1, c);
    out += (out.size() > 1 ? ", \"" : "\"") + q + "\"";
  }
  return out + "]";
}

// Four robots for three simulated seconds. The lossy link repairs a lost sample within a few
// 250 ms heartbeats; the step deadline leaves room for an unlucky run of them, so the world
// never steps without a command (which would change the run).
std::string lossy_scenario(Processes& p) {
  return p.write("lossy.yaml", small_scenario(4, 3.0, "clock: {step_deadline_s: 8}\n"));
}

void check_same_run(const Processes& p, const fs::path& out, const std::string& scenario,
                    const Result& launch) {
  INFO("swarm launch said:\n"
       << launch.output << "\nworld log:\n"
       << slurp(out / "logs/world_server.log") << "\nagent 3 log:\n"
       << slurp(out / "logs/robot_agent_3.log"));
  REQUIRE(launch.code == 0);
  const auto s = read_json(out / "summary.json");
  CHECK(s["ticks"] == 30);
  CHECK(s["missed_commands"] == 0);
  CHECK(s["ticks_without_deliveries"] == 0);
  CHECK(s["robots_lost"].empty());
  CHECK(s["trajectory_hash"] ==
        read_json(p.run_in_process(scenario) / "summary.json")["trajectory_hash"]);
  // Every process's log came back to the launch's run directory.
  for (const char* name : {"world_server", "comm_bridge", "robot_agent_0", "robot_agent_3"}) {
    CHECK(slurp(out / "logs" / (std::string(name) + ".log")).find("world session") !=
          std::string::npos);
  }
}

}  // namespace

TEST_CASE(
    "swarm launch --hosts over two namespaces with 10 % loss and 20 ms delay is swarm run's run",
    "[distributed][multihost][hosts]") {
  TwoHosts::skip_unless_possible();
  TwoHosts hosts(20, 10);  // 20 ms delay, 10 % loss, each way
  hosts.skip_unless_ok();
  if (hosts.relayed())
    WARN("no netem in this kernel: the link is a user-space relay (TUN devices)");
  Processes p(20);
  const std::string sc = lossy_scenario(p);
  // World and bridge on host a with robot 0; robots 1-3 on host b, whose frames and commands
  // cross the link.
  const std::string inventory =
      p.write("hosts.yaml",
              "world: a\nbridge: a\nhosts:\n"
              "  - name: a\n    address: " +
                  TwoHosts::address("a") + "\n    reach: {prefix: " + yaml_words(hosts.on("a")) +
                  "}\n    robots: 0\n"
                  "  - name: b\n    address: " +
                  TwoHosts::address("b") + "\n    reach: {prefix: " + yaml_words(hosts.on("b")) +
                  "}\n    robots: 1-3\n");
  const fs::path out = p.dir() / "launched";
  const long long before = hosts.received_by_b();
  const Result r = swarm_test::swarm("launch " + sc + " --hosts " + inventory + " --domain " +
                                     p.domain() + " --out " + out.string());
  check_same_run(p, out, sc, r);
  // The frames of robots 1-3 went over the link (30 ticks of 3 frames; discovery is far less).
  CHECK(hosts.received_by_b() - before > 30 * 1000);
  CHECK(processes_on_domain(p.domain()) == 0);
}

TEST_CASE(
    "swarm launch --hosts with the world on an ssh host brings its run directory and logs "
    "back, and leaves nothing there",
    "[distributed][multihost][hosts]") {
  TwoHosts::skip_unless_possible();
  TwoHosts hosts(20, 10);
  hosts.skip_unless_ok();
  Processes p(21);
  const std::string sc = lossy_scenario(p);
  // Host a is reached through a stand-in for ssh that enters its namespace, drops the target
  // and has a shell run the rest, as sshd has the login shell do: everything the launch does
  // over ssh (the scenario's copy, the log streams, the run directory's tar, the clean-up) runs
  // as it would on a machine that shares no files with this one.
  std::vector<std::string> fake_ssh = hosts.on("a");
  fake_ssh.insert(fake_ssh.end(), {"sh", "-c", "shift; exec sh -c \"$*\"", "fake-ssh"});
  const fs::path remote = p.dir() / "remote work";
  fs::create_directories(remote);
  const std::string inventory =
      p.write("hosts.yaml",
              "world: a\nhosts:\n"
              "  - name: a\n    address: " +
                  TwoHosts::address("a") + "\n    reach: {ssh: test@a, ssh_command: " +
                  yaml_words(fake_ssh) + "}\n    work_dir: \"" + remote.string() +
                  "\"\n    robots: 0-1\n"
                  "  - name: b\n    reach: {prefix: " +
                  yaml_words(hosts.on("b")) + "}\n    robots: 2-3\n");
  const fs::path out = p.dir() / "launched";
  const Result r = swarm_test::swarm("launch " + sc + " --hosts " + inventory + " --domain " +
                                     p.domain() + " --out '" + out.string() + "'");
  check_same_run(p, out, sc, r);
  CHECK(fs::exists(out / "scenario.resolved.yaml"));
  CHECK(fs::is_empty(remote));  // the launch's directory there is gone
  CHECK(processes_on_domain(p.domain()) == 0);
}

TEST_CASE("swarm launch refuses a bad hosts file with exit code 2, every problem named, before it "
          "starts or writes anything",
          "[hosts]") {
  TempDir dir;
  const std::string sc = dir.write("four.yaml", small_scenario(4, 1.0));
  const std::string inventory = dir.write("hosts.yaml",
                                          "world: a\n"
                                          "hosts:\n"
                                          "  - {name: a, address: 10.0.0.1, robots: 0-2}\n"
                                          "  - {name: b, robots: 2, reach: {ssh: b, prefix: x}}\n");
  const fs::path out = dir.path / "run";
  const Result r = swarm_test::swarm("launch " + sc + " --hosts " + inventory + " --out " +
                                     out.string() + " --domain 22");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find("hosts.yaml:4: hosts[1].robots: robot 2 is already on host a (line 3)") !=
        std::string::npos);
  CHECK(r.output.find("hosts.yaml:4: hosts[1].reach: give exactly one of prefix and ssh") !=
        std::string::npos);
  CHECK(r.output.find("robot 3 is on no host") != std::string::npos);
  CHECK(!fs::exists(out));
  const Result f = swarm_test::swarm("launch " + sc + " --hosts " + inventory + " --out " +
                                     out.string() + " --domain 22 --firmware 1=robot_firmware");
  CHECK(f.code == 2);
  CHECK(f.output.find("--firmware does not go with --hosts") != std::string::npos);
  CHECK(!fs::exists(out));
}
