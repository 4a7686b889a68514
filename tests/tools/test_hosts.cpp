// swarm launch --hosts: the inventory's checks, and the commands that start processes on its
// hosts, ssh's included. ssh itself needs a second machine, so here a stand-in client does what
// ssh does with its arguments (joins them with spaces and has a shell run the line).
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/cli.h"
#include "support/files.h"
#include "host_plan.h"
#include "hosts.h"

using namespace swarm;
using swarm_test::TempDir;

namespace {

// The problems of an inventory that must be refused.
std::vector<std::string> problems(const std::string& text, int robots = 4) {
  try {
    parse_inventory(text, "hosts.yaml", robots, "/opt/swarm/bin");
  } catch (const InventoryError& e) {
    return e.problems();
  }
  FAIL("the inventory was accepted:\n" << text);
  return {};
}

bool has(const std::vector<std::string>& list, const std::string& text) {
  for (const auto& s : list) {
    if (s.find(text) != std::string::npos) return true;
  }
  return false;
}

// What `sh -c LINE` prints.
std::string shell_output(const std::string& line) {
  FILE* p = popen(line.c_str(), "r");
  REQUIRE(p);
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  pclose(p);
  return out;
}

// Words no shell may change: quotes, expansions, globs, white space, an empty word, an option.
const std::vector<std::string> kAwkwardWords = {
    "it's",       "\"quoted\"", "$HOME", "$(echo no)",  "`echo no`", "a b",
    "tab\there",  "new\nline",  "*",     "back\\slash", "",          "-n",
    "semi;colon", "amp&",       "pipe|", "~",           "!bang",     "{a,b}"};

// A stand-in for ssh: drops the target, then has a shell run the rest joined by spaces, as
// sshd has the remote login shell do.
const std::vector<std::string> kFakeSsh = {"sh", "-c", "shift; exec sh -c \"$*\"", "fake-ssh"};

Host ssh_host() {
  Host h;
  h.name = "far";
  h.address = "10.0.0.9";
  h.reach.kind = HostReach::Kind::kSsh;
  h.reach.ssh_target = "user@far";
  h.reach.ssh_command = kFakeSsh;
  return h;
}

// Waits at most `timeout_s` for `pid`; its exit code, or -1 (then it is killed).
int wait_bounded(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

}  // namespace

TEST_CASE("an inventory places world, bridge and every robot on its hosts", "[hosts]") {
  const Inventory inv = parse_inventory(R"(world: a
bridge: b
hosts:
  - name: a
    address: 10.0.0.1
    reach: {prefix: "ip netns exec ns1"}
    robots: "0-1,4"
  - name: b
    address: 10.0.0.2
    reach: {ssh: me@b.lab, ssh_command: [ssh, -p, "2222"]}
    bin: /home/me/swarmsim/bin
    work_dir: /scratch
    robots: [2, "3"]
  - name: c
    reach: local
)",
                                        "hosts.yaml", 5, "/opt/swarm/bin");
  REQUIRE(inv.hosts.size() == 3);
  CHECK(inv.world == 0);
  CHECK(inv.bridge == 1);
  CHECK(inv.robot_host == std::vector<std::size_t>{0, 0, 1, 1, 0});
  const Host &a = inv.hosts[0], &b = inv.hosts[1], &c = inv.hosts[2];
  CHECK(a.reach.kind == HostReach::Kind::kPrefix);
  CHECK(a.reach.prefix == std::vector<std::string>{"ip", "netns", "exec", "ns1"});
  CHECK(a.bin_dir == "/opt/swarm/bin");
  CHECK(a.robots == std::vector<int>{0, 1, 4});
  CHECK(a.line == 4);
  CHECK(b.reach.kind == HostReach::Kind::kSsh);
  CHECK(b.reach.ssh_target == "me@b.lab");
  CHECK(b.reach.ssh_command == std::vector<std::string>{"ssh", "-p", "2222"});
  CHECK(b.bin_dir == "/home/me/swarmsim/bin");
  CHECK(b.work_dir == "/scratch");
  CHECK(c.reach.kind == HostReach::Kind::kLocal);
  CHECK(c.robots.empty());
}

TEST_CASE("one host needs no world key and no address", "[hosts]") {
  const Inventory inv =
      parse_inventory("hosts: [{name: only, robots: 0-2}]\n", "hosts.yaml", 3, "/bin");
  CHECK(inv.world == 0);
  CHECK(inv.bridge == 0);
  CHECK(inv.hosts[0].reach.kind == HostReach::Kind::kLocal);
  CHECK(inv.hosts[0].reach.ssh_command == std::vector<std::string>{"ssh", "-o", "BatchMode=yes"});
}

TEST_CASE("an inventory's problems are all reported at once, each with its line", "[hosts]") {
  const auto p = problems(R"(world: x
hosts:
  - name: a
    address: 10.0.0.1
    robots: 0-2
    colour: red
  - name: b
    address: not.an.address
    reach: {prefix: nsenter, ssh: b}
    robots: 2,9
  - name: a
)");
  INFO([&] {
    std::string all;
    for (const auto& s : p) all += s + "\n";
    return all;
  }());
  CHECK(has(p, "hosts.yaml:6: hosts[0].colour: unknown key"));
  CHECK(has(p, "hosts.yaml:8: hosts[1].address: 'not.an.address' is not an IPv4 address"));
  CHECK(has(p, "hosts.yaml:9: hosts[1].reach: give exactly one of prefix and ssh"));
  CHECK(has(p, "hosts.yaml:10: hosts[1].robots: robot 2 is already on host a (line 3)"));
  CHECK(has(p, "hosts.yaml:10: hosts[1].robots: robot 9 is not in the run (its robots are 0..3)"));
  CHECK(has(p, "hosts.yaml:11: hosts[2].name: host a is named twice"));
  CHECK(has(p, "hosts: robot 3 is on no host"));
  CHECK(has(p, "hosts.yaml:1: world: no host is named x"));
}

TEST_CASE("an inventory refuses what it cannot use", "[hosts]") {
  CHECK(has(problems("[a, b]\n"), "hosts.yaml:1: an inventory is a map"));
  CHECK(has(problems("hosts: {a: 1}\n"), "hosts: expected a list of hosts"));
  CHECK(has(problems("hosts: [\n"), "not valid YAML"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3}, {name: b}]\n"), "world: missing"));
  CHECK(has(problems("world: a\nhosts: [{name: a, robots: 0-3}, {name: b}]\n"),
            "hosts[0].address: the world's host needs the address"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3, [x]: 1}]\n"), "a key must be a plain name"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3, reach: {ssh: -oProxyCommand=x}}]\n"),
            "may not start with -"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3, reach: {prefix: []}}]\n"), "got nothing"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3, reach: ftp}]\n"), "expected local"));
  CHECK(has(problems("hosts: [{name: a, robots: 0-3, work_dir: /x}]\n"), "only for ssh hosts"));
  CHECK(has(problems("hosts: [{name: a, robots: 3-1}]\n"), "empty range"));
  CHECK(has(problems("hosts: [{name: a, robots: {x: 1}}]\n"), "expected robot ids"));
  CHECK(has(problems("hosts: [{name: a, robots: \"0-3\", address: [1]}]\n"),
            "address: expected a non-empty text"));
}

TEST_CASE("robot lists take ids and inclusive ranges", "[hosts]") {
  CHECK(parse_robot_list("0-2,7, 9") == std::vector<int>{0, 1, 2, 7, 9});
  CHECK(parse_robot_list("5") == std::vector<int>{5});
  CHECK_THROWS_AS(parse_robot_list("-1"), std::invalid_argument);
  CHECK_THROWS_AS(parse_robot_list("1,,2"), std::invalid_argument);
  CHECK_THROWS_AS(parse_robot_list("a"), std::invalid_argument);
  CHECK_THROWS_AS(parse_robot_list("+3"), std::invalid_argument);
}

TEST_CASE("a shell runs quoted words as exactly those words", "[hosts]") {
  CHECK(shell_word("plain/path-1.log") == "plain/path-1.log");
  CHECK(shell_word("it's") == "'it'\\''s'");
  CHECK(shell_word("") == "''");
  std::vector<std::string> words = {"printf", "[%s]"};
  std::string expected;
  for (const auto& w : kAwkwardWords) {
    words.push_back(w);
    expected += "[" + w + "]";
  }
  CHECK(shell_output(shell_line(words)) == expected);
}

TEST_CASE("commands on a host: as is, after the prefix, or through ssh's remote shell", "[hosts]") {
  Host local;
  CHECK(command_on(local, {"robot_agent", "--id", "3"}) ==
        std::vector<std::string>{"robot_agent", "--id", "3"});
  Host ns;
  ns.reach.kind = HostReach::Kind::kPrefix;
  ns.reach.prefix = {"ip", "netns", "exec", "ns 1"};
  CHECK(command_on(ns, {"robot_agent", "--id", "3"}) ==
        std::vector<std::string>{"ip", "netns", "exec", "ns 1", "robot_agent", "--id", "3"});
  Host far = ssh_host();
  far.reach.ssh_command = {"ssh", "-o", "BatchMode=yes"};
  const auto cmd = command_on(far, {"/opt/bin/robot_agent", "--log", "/dev/fd/3"});
  REQUIRE(cmd.size() == 5);
  CHECK(std::vector<std::string>(cmd.begin(), cmd.begin() + 4) ==
        std::vector<std::string>{"ssh", "-o", "BatchMode=yes", "user@far"});
  // One word for the remote login shell: sh -c and the script, quoted.
  CHECK(cmd[4] ==
        "sh -c " + shell_word(remote_script({"/opt/bin/robot_agent", "--log", "/dev/fd/3"})));
  CHECK(shell_on(far, "rm -rf '/tmp/x y'")[4] == "sh -c " + shell_word("rm -rf '/tmp/x y'"));
}

TEST_CASE(
    "through ssh a process gets its arguments unchanged, its log and output come back "
    "apart, and its exit code is ssh's",
    "[hosts]") {
  TempDir dir;
  Inventory inv;
  inv.hosts = {ssh_host()};
  inv.robot_host = {0};
  HostPlan plan(inv, dir.path.string(), 20);
  // The "process" writes its arguments to its log (fd 3, as --log /dev/fd/3 does), prints a
  // line on stdout and one on stderr, and exits 7.
  std::vector<std::string> argv = {
      "sh", "-c", "printf '[%s]' \"$@\" >>/dev/fd/3; echo printed; echo warned >&2; exit 7",
      "zero"};
  std::string expected;
  for (const auto& w : kAwkwardWords) {
    argv.push_back(w);
    expected += "[" + w + "]";
  }
  const std::string log = (dir.path / "p.log").string(), out = (dir.path / "p.out").string();
  const pid_t pid = plan.spawn(inv.hosts[0], argv, log, out);
  // It ends by itself although ssh's stdin stays open (the plan holds it).
  CHECK(wait_bounded(pid, 30) == 7);
  CHECK(swarm_test::slurp(log) == expected);
  CHECK(swarm_test::slurp(out) == "printed\nwarned\n");
}

TEST_CASE("a remote process is stopped when the launch closes ssh's stdin", "[hosts]") {
  TempDir dir;
  Inventory inv;
  inv.hosts = {ssh_host()};
  inv.robot_host = {0};
  const std::string marker = (dir.path / "stopped").string(), log = (dir.path / "p.log").string();
  pid_t pid = 0;
  {
    HostPlan plan(inv, dir.path.string(), 20);
    // Says when it is stopped by SIGTERM, as the world server and the agents stop on it.
    pid = plan.spawn(inv.hosts[0],
                     {"sh", "-c",
                      "trap 'echo term > " + marker +
                          "; exit 143' TERM; "
                          "echo ready >&3; while :; do sleep 0.1; done"},
                     log, (dir.path / "p.out").string());
    for (int i = 0; i < 3000 && swarm_test::slurp(log).empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    REQUIRE(swarm_test::slurp(log) == "ready\n");
  }  // the plan closes ssh's stdin, as a launch that ends or dies does
  CHECK(wait_bounded(pid, 30) == 143);
  CHECK(swarm_test::slurp(marker) == "term\n");
}
