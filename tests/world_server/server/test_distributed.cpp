// The distributed run as users run it: world server, comm bridge and agent processes over
// Fast DDS, each test on its own DDS domain, loopback only. Every process a test starts is
// stopped by pid when the test ends.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "swarm/idl/participant_ids.h"
#include "swarm/idl/shared_memory_ports.h"
#include "swarm/idl/world_watch.h"
#include "swarm/recording/mcap_recording.h"
#include "support/processes.h"

using namespace swarm_test;

TEST_CASE("a client starts over on a new world session and when a world stream falls silent (3 s in a run, 15 s before)",
          "[distributed][world_watch]") {
  using namespace std::chrono_literals;
  swarm::idl::WorldWatch w(3s);
  const swarm::idl::WorldWatch::Clock::time_point t0{};
  w.connected();
  // Never heard a world: wait for one as long as it takes.
  CHECK_FALSE(w.silent(t0 + 1h));
  // A sample sent once (the run configuration) starts no silence clock.
  CHECK(w.heard(7, t0 + 1s, false));
  CHECK_FALSE(w.silent(t0 + 1h));
  // A stream does: before the run, after 15 s of silence.
  CHECK(w.heard(7, t0 + 2s, true));
  CHECK_FALSE(w.silent(t0 + 17s));
  CHECK(w.silent(t0 + 17s + 1ms));
  // Once the run is on, after 3 s.
  w.set_running(true);
  CHECK(w.heard(7, t0 + 3s, true));
  CHECK_FALSE(w.silent(t0 + 6s));
  CHECK_FALSE(w.restart_due(t0 + 6s));
  CHECK(w.silent(t0 + 6s + 1ms));
  CHECK(w.restart_due(t0 + 6s + 1ms) == std::string("nothing from the world"));
  // A replacement participant waits as long as it takes, and takes the session it hears first.
  w.connected();
  CHECK_FALSE(w.silent(t0 + 1h));
  CHECK(w.heard(8, t0 + 1h, false));
  REQUIRE(w.session() == 8u);
  // Another session on a participant that heard one: start over; the new session is then the
  // client's own.
  CHECK_FALSE(w.heard(9, t0 + 1h + 1s, true));
  REQUIRE(w.session() == 9u);
  CHECK(w.restart_due(t0 + 1h + 1s) == std::string("new world session 0000000000000009"));
  CHECK_FALSE(w.heard(9, t0 + 1h + 1s, true));  // ignored until the participant is replaced
  w.connected();
  CHECK_FALSE(w.restart_due(t0 + 1h + 1s));
  CHECK(w.heard(9, t0 + 1h + 2s, true));
  CHECK_FALSE(w.silent(t0 + 1h + 5s + 1ms));  // a new participant has not heard the run is on
  w.set_running(true);
  CHECK_FALSE(w.silent(t0 + 1h + 5s));
  CHECK(w.silent(t0 + 1h + 5s + 1ms));
}

TEST_CASE("a client waits for a silent world whose process lives, and starts over once that process is gone or another",
          "[distributed][world_watch]") {
  using namespace std::chrono_literals;
  swarm::idl::WorldWatch w(3s);
  int reader = 1234;        // the pid that reads the world's discovery port
  bool world_alive = true;  // whether process 1234 exists
  w.follow_world_process([&] { return reader; },
                         [&](int pid) { return pid == 1234 && world_alive; });
  const swarm::idl::WorldWatch::Clock::time_point t0{};
  w.connected();
  w.set_running(true);
  CHECK(w.heard(7, t0, true));
  // Silent for 10 s while its process lives: a world that stalls, not a dead one.
  CHECK(w.silent(t0 + 10s));
  CHECK(w.stalled(t0 + 10s));
  CHECK_FALSE(w.restart_due(t0 + 10s));
  CHECK(w.silent_s(t0 + 10s) == Approx(10.0));
  // Heard again: neither.
  CHECK(w.heard(7, t0 + 11s, true));
  CHECK_FALSE(w.stalled(t0 + 12s));
  // The port without a reader while the world's process lives (a world reopening its port as
  // it resumes): still a stall.
  reader = 0;
  CHECK(w.stalled(t0 + 15s));
  CHECK_FALSE(w.restart_due(t0 + 15s));
  // Its process gone, or another world's on the port: start over.
  world_alive = false;
  CHECK(w.restart_due(t0 + 15s) == std::string("nothing from the world"));
  world_alive = true;
  reader = 999;
  CHECK(w.restart_due(t0 + 15s) == std::string("nothing from the world"));
  // A new participant remembers the process it hears first.
  w.connected();
  w.set_running(true);
  CHECK(w.heard(8, t0 + 20s, true));
  CHECK(w.stalled(t0 + 24s));
}

TEST_CASE("across hosts a client waits for a silent world whose participants live, and starts over once one is lost",
          "[distributed][world_watch]") {
  using namespace std::chrono_literals;
  swarm::idl::WorldWatch w(3s);
  std::uint64_t losses = 0;  // world participants dropped or removed (WorldParticipantsListener)
  int present = 0;           // world participants known now
  w.follow_world_participants([&] { return losses; }, [&] { return present; });
  const swarm::idl::WorldWatch::Clock::time_point t0{};
  w.connected();
  // The world is heard before its participants are discovered: a silence then is a death.
  CHECK(w.heard(7, t0, true));
  CHECK(w.restart_due(t0 + 16s) == std::string("nothing from the world"));
  // Its two participants (the discovery server and the endpoints') known: a silence is a stall,
  // in the join (15 s) as in the run (3 s).
  present = 2;
  CHECK(w.stalled(t0 + 16s));
  CHECK_FALSE(w.restart_due(t0 + 16s));
  w.set_running(true);
  CHECK(w.heard(7, t0 + 20s, true));
  CHECK_FALSE(w.stalled(t0 + 23s));
  CHECK(w.stalled(t0 + 60s));
  CHECK_FALSE(w.restart_due(t0 + 60s));
  // One lease runs out: the world died, even while the other participant is still known, and
  // even if a participant of that name is discovered again (a new world, to be heard afresh).
  present = 1;
  losses = 1;
  CHECK_FALSE(w.stalled(t0 + 60s));
  CHECK(w.restart_due(t0 + 60s) == std::string("nothing from the world"));
  present = 2;
  CHECK(w.restart_due(t0 + 60s) == std::string("nothing from the world"));
  // A new participant (its listener reset) counts from the world it hears first.
  losses = 0;
  w.connected();
  w.set_running(true);
  CHECK(w.heard(8, t0 + 70s, true));
  CHECK(w.stalled(t0 + 80s));
  // A loss counted before the world was heard is not this world's.
  losses = 3;
  w.connected();
  w.set_running(true);
  CHECK(w.heard(9, t0 + 90s, true));
  CHECK(w.stalled(t0 + 100s));
}

TEST_CASE("an agent joins again only when the world's status goes on without its frames, never while the world stalls",
          "[distributed][world_watch]") {
  using namespace std::chrono_literals;
  swarm::idl::FrameWatch f(3s);
  const swarm::idl::FrameWatch::Clock::time_point t0{};
  f.status(100, t0);
  f.joined();  // frames from tick 100 on
  f.frame(100);
  f.status(101, t0 + 100ms);  // tick 100 done; the frame of 101 comes next
  CHECK_FALSE(f.rejoin_due(t0 + 1h));
  // The world stalls between two ticks for ever: its status stays at 101 (repeated by its
  // liveness thread), no frame comes, and no rejoin is due, however long.
  f.status(101, t0 + 10s);
  CHECK_FALSE(f.rejoin_due(t0 + 1h));
  // A lost frame is forgiven by the next one.
  f.status(103, t0 + 11s);
  f.frame(103);
  f.status(104, t0 + 12s);
  CHECK_FALSE(f.rejoin_due(t0 + 20s));
  // The world goes on without this robot (it dropped it): due once that lasted 3 s.
  f.status(106, t0 + 30s);
  CHECK_FALSE(f.rejoin_due(t0 + 33s));
  f.status(150, t0 + 33s);
  CHECK(f.rejoin_due(t0 + 33s + 1ms));
  CHECK(f.world_tick() == 150);
  CHECK(f.last_frame_tick() == 103);
  // Joined again: its frames start with the world's tick.
  f.joined();
  CHECK_FALSE(f.rejoin_due(t0 + 40s));
  f.status(151, t0 + 40s);
  CHECK_FALSE(f.rejoin_due(t0 + 50s));
}

TEST_CASE("a shared-memory port's reader is alive while it holds its lock, and mappings are seen",
          "[distributed][shm_ports]") {
  namespace idl = swarm::idl;
  const int port = 99;  // below every port Fast DDS uses
  idl::remove_shared_memory_port(port);
  CHECK(idl::port_reader(port) == idl::PortReader::none);
  const std::string lock_file = idl::shared_memory_port_file(port) + "_el";
  const int fd = open(lock_file.c_str(), O_RDWR | O_CREAT, 0666);
  REQUIRE(fd >= 0);
  CHECK(idl::port_reader(port) == idl::PortReader::dead);  // a reader left it behind
  REQUIRE(flock(fd, LOCK_EX) == 0);
  CHECK(idl::port_reader(port) == idl::PortReader::alive);
  close(fd);
  CHECK(idl::port_reader(port) == idl::PortReader::dead);

  // Another process maps the segment (as Fast DDS does), then goes away.
  const std::string segment = idl::shared_memory_port_file(port);
  std::ofstream(segment) << std::string(4096, '\0');
  CHECK_FALSE(idl::port_mapped_by_others(port));
  int ready[2];
  REQUIRE(pipe(ready) == 0);
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    const int sfd = open(segment.c_str(), O_RDWR);
    void* m = mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED, sfd, 0);
    const char ok = m == MAP_FAILED ? 'n' : 'y';
    if (write(ready[1], &ok, 1) != 1) _exit(1);
    pause();
    _exit(0);
  }
  char ok = 0;
  REQUIRE(read(ready[0], &ok, 1) == 1);
  REQUIRE(ok == 'y');
  CHECK(idl::port_mapped_by_others(port));
  std::remove(segment.c_str());  // a removed segment still counts while it is mapped
  CHECK(idl::port_mapped_by_others(port));
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  CHECK_FALSE(idl::port_mapped_by_others(port));
  close(ready[0]);
  close(ready[1]);
  CHECK(idl::remove_shared_memory_port(port) == 1);  // the lock file
}

TEST_CASE("in-process and distributed runs of a 5-robot, 300-tick scenario give the same trajectory",
          "[distributed][parity]") {
  Processes p(31);
  const std::string sc = p.write("parity.yaml", small_scenario(5, 30.0,
                                                               "comm: {collisions: probabilistic}\n"));
  const fs::path in_process = p.run_in_process(sc);
  const fs::path launched = p.launch(sc);
  const auto a = read_json(in_process / "summary.json");
  const auto b = read_json(launched / "summary.json");
  REQUIRE(a["ticks"] == 300);
  REQUIRE(b["trajectory_hash"] == a["trajectory_hash"]);
  REQUIRE(b["missed_commands"] == 0);
  check_same_run(in_process, launched);  // every metric but timing, and the time series
}

TEST_CASE("swarm launch --duration S simulates S seconds, and --record writes swarm run's recording",
          "[distributed][parity][cli]") {
  Processes p(42);
  const std::string sc = p.write("short.yaml", small_scenario(3, 30.0));
  const fs::path launched = p.launch(sc, "--duration 2.5 --record --record-csv --seed 5");
  const fs::path in_process = p.run_in_process(sc, "--duration 2.5 --record --record-csv --seed 5");
  const auto s = read_json(launched / "summary.json");
  CHECK(s["ticks"] == 25);
  CHECK(s["sim_time_s"].get<double>() == Approx(2.5));
  CHECK(s["seed"] == 5);
  CHECK(s["trajectory_hash"] == read_json(in_process / "summary.json")["trajectory_hash"]);
  CHECK(slurp(launched / "recording.csv") == slurp(in_process / "recording.csv"));
  // recording.mcap: the same poses, tick by tick, to the bit.
  {
    std::vector<std::vector<swarm::Pose>> poses[2];
    int k = 0;
    for (const fs::path& dir : {launched, in_process}) {
      swarm::RecordingReader r((dir / "recording.mcap").string());
      r.for_each_tick([&](const swarm::RecordedTick& t) { poses[k].push_back(t.poses); });
      ++k;
    }
    REQUIRE(poses[0].size() == 26);
    REQUIRE(poses[1].size() == 26);
    for (std::size_t t = 0; t < poses[0].size(); ++t) {
      REQUIRE(poses[0][t].size() == poses[1][t].size());
      for (std::size_t i = 0; i < poses[0][t].size(); ++i) {
        CHECK(poses[0][t][i].x_m == poses[1][t][i].x_m);
        CHECK(poses[0][t][i].y_m == poses[1][t][i].y_m);
        CHECK(poses[0][t][i].theta_rad == poses[1][t][i].theta_rad);
      }
    }
    // ... and, the runs being the same run, the same file.
    CHECK(slurp(launched / "recording.mcap") == slurp(in_process / "recording.mcap"));
  }
  CHECK(slurp(launched / "scenario.resolved.yaml") == slurp(in_process / "scenario.resolved.yaml"));
  // An option of swarm run that has no meaning here is refused with the reason, before anything
  // starts.
  const std::string refused = (p.dir() / "refused.txt").string();
  CHECK(std::system((bin("swarm") + " launch " + sc + " --threads 2 --domain " + p.domain() +
                     " --out " + (p.dir() / "no").string() + " 2>" + refused).c_str()) != 0);
  CHECK(slurp(refused).find("--threads does not apply to a distributed run") != std::string::npos);
  CHECK_FALSE(fs::exists(p.dir() / "no"));
}

TEST_CASE("a process that takes one of its robots makes swarm launch fail", "[distributed][faults]") {
  Processes p(44);
  const std::string sc = p.write("squat.yaml", small_scenario(3, 5.0));
  // An agent for robot 0 started before the launch: it joins as soon as the world is up.
  const pid_t squatter = p.start_agent(0);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::string err = (p.dir() / "launch.err").string();
  const int status = std::system((bin("swarm") + " launch " + sc + " --domain " + p.domain() +
                                  " --out " + (p.dir() / "launched").string() + " >/dev/null 2>" +
                                  err).c_str());
  const int launch_rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  const int squatter_rc = p.wait(squatter, 30);
  INFO(slurp(err));
  // Whoever asks first drives robot 0 (on a loaded machine the squatter may also come too late
  // to ask at all, or take up robot 0 after the launch's agent lost it). The launch fails,
  // saying why, exactly when the world refused one of the launch's own agents.
  const auto launched = read_json(p.dir() / "launched" / "launch.json");
  const bool own_refused = launched["processes"]["robot_agent_0"]["exit_code"] == 3;
  INFO("squatter exit " << squatter_rc << "; launch's robot_agent_0 "
                        << launched["processes"]["robot_agent_0"].dump());
  CHECK(launch_rc == (own_refused ? 3 : 0));
  if (own_refused) {
    CHECK(slurp(err).find("refused this launch's robot_agent_0") != std::string::npos);
    CHECK(slurp(p.dir() / "agent0-1.log").find("joined world session") != std::string::npos);
  }
}

TEST_CASE("a participant that never joined cannot drive a robot: its commands are counted as "
          "an impostor's and the run is unchanged",
          "[distributed][faults][security]") {
  Processes p(45);
  const std::string sc = p.write("impostor.yaml", small_scenario(3, 6.0));
  const fs::path in_process = p.run_in_process(sc);
  p.start_world(sc);
  p.start_bridge();
  const pid_t impostor = p.start("impostor", {bin("impostor"), "--robot", "2", "--domain",
                                              p.domain(), "--seconds", "120"});
  // The agents start once the impostor hears robot 2's frames (on a loaded machine discovery
  // can take seconds: the run must not be over before the impostor is in it).
  REQUIRE(wait_for_text(p.dir() / "impostor.out", "frame reader matched", 60));
  for (int r = 0; r < 3; ++r) p.start_agent(r);
  REQUIRE(p.wait_world(120) == 0);
  kill(impostor, SIGTERM);
  p.wait(impostor, 10);
  const auto s = p.summary();
  CHECK(s["rejected_samples"].value("impostor", 0) > 10);
  CHECK(s["missed_commands"] == 0);
  CHECK(s["trajectory_hash"] == read_json(in_process / "summary.json")["trajectory_hash"]);
}

TEST_CASE("a 10-agent launch runs to the end and every process it started is gone afterwards",
          "[distributed]") {
  Processes p(32);
  const std::string sc = p.write("ten.yaml", small_scenario(10, 20.0));
  const fs::path out = p.launch(sc);
  const auto s = read_json(out / "summary.json");
  REQUIRE(s["ticks"] == 200);
  REQUIRE(s["robots"] == 10);
  REQUIRE(s["robots_lost"].empty());
  for (int r = 0; r < 10; ++r) REQUIRE(fs::exists(out / "logs" / ("robot_agent_" + std::to_string(r) + ".log")));
  REQUIRE(fs::exists(out / "logs" / "world_server.log"));
  REQUIRE(fs::exists(out / "logs" / "comm_bridge.log"));
  REQUIRE(processes_on_domain(p.domain()) == 0);
  // Nothing of the domain is left in /dev/shm: neither port files nor participant lock files.
  const int first = swarm::idl::metatraffic_port(32, 0);
  const int last = swarm::idl::metatraffic_port(32, swarm::idl::kMaxParticipantId) + 1;
  int left = 0;
  for (const auto& entry : fs::directory_iterator("/dev/shm")) {
    std::string name = entry.path().filename();
    left += name.rfind("swarmsim_domain" + p.domain() + "_", 0) == 0;
    if (name.rfind("sem.", 0) == 0) name = name.substr(4);
    if (name.rfind("fastrtps_port", 0) != 0) continue;
    const int port = std::atoi(name.c_str() + 13);
    left += (port >= first && port <= last) || port == swarm::idl::kDiscoveryPortBase + 32;
  }
  CHECK(left == 0);
}

// The children of `parent` named `comm`: pid and command line (arguments joined by spaces).
static std::map<pid_t, std::string> children_named(pid_t parent, const std::string& comm) {
  std::map<pid_t, std::string> out;
  for (const auto& [pid, cmd] : command_lines()) {
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');  // pid (comm) state ppid ...
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid == parent && line.substr(line.find('(') + 1, close - line.find('(') - 1) == comm) {
      out[pid] = cmd;
    }
  }
  return out;
}

TEST_CASE("swarm launch forks its agents, each shown as robot_agent with its own command line, and "
          "--exec-agents, which starts the program instead, gives the same run",
          "[distributed][parity]") {
  Processes p(26);
  const std::string sc = p.write("fork.yaml", small_scenario(4, 100.0));
  const fs::path out = p.dir() / "run";  // where p.tick() reads the status
  const pid_t launch = p.start_group("launch", {"/bin/sh", "-c", "exec " + bin("swarm") +
                                                    " launch " + sc + " --domain " + p.domain() +
                                                    " --out " + out.string()});
  REQUIRE(p.wait_for_tick(1));
  // ps, pgrep -f and tools/bench_common.sh find an agent by its name and `--id K`.
  const auto agents = children_named(launch, "robot_agent");
  std::set<std::string> ids;
  for (const auto& [pid, cmd] : agents) {
    INFO(cmd);
    const auto at = cmd.find("robot_agent --id ");
    REQUIRE(at != std::string::npos);
    CHECK(cmd.find(" --domain " + p.domain() + " ") != std::string::npos);
    ids.insert(cmd.substr(at + 17, cmd.find(' ', at + 17) - at - 17));
  }
  CHECK(ids == std::set<std::string>{"0", "1", "2", "3"});
  REQUIRE(p.wait(launch, 120) == 0);
  const auto forked = read_json(out / "summary.json");
  const auto exec = read_json(p.launch(sc, "--exec-agents", "exec") / "summary.json");
  const auto in_process = read_json(p.run_in_process(sc) / "summary.json");
  REQUIRE(forked["ticks"] == 1000);
  CHECK(forked["missed_commands"] == 0);
  CHECK(exec["missed_commands"] == 0);
  CHECK(forked["trajectory_hash"] == in_process["trajectory_hash"]);
  CHECK(exec["trajectory_hash"] == in_process["trajectory_hash"]);
  CHECK(processes_on_domain(p.domain()) == 0);
}

TEST_CASE("a launch that starts agents three at a time, as others join, is the in-process run",
          "[distributed]") {
  Processes p(40);
  const std::string sc = p.write("stream.yaml", small_scenario(10, 20.0));
  const fs::path in_process = p.run_in_process(sc);
  // The launch starts agents 3 to 9 only once it reads joins in the world's status: if it did
  // not, the world would give up after its join timeout.
  const auto s = read_json(p.launch(sc, "--joining 3 --join-timeout 30") / "summary.json");
  REQUIRE(s["robots"] == 10);
  REQUIRE(s["robots_lost"].empty());
  REQUIRE(s["missed_commands"] == 0);
  REQUIRE(s["trajectory_hash"] == read_json(in_process / "summary.json")["trajectory_hash"]);
  REQUIRE(processes_on_domain(p.domain()) == 0);
}

TEST_CASE("a killed agent is reported lost, the run finishes, and a restarted agent rejoins",
          "[distributed][faults]") {
  Processes p(33);
  // Long enough (18000 ticks, about 20 s alone here) for the restarted agent to join before the
  // run ends: with 6000 ticks, a suite running beside it once let the world finish 8 s after
  // the loss, before the new agent had read the run config.
  const std::string sc = p.write("kill.yaml", small_scenario(6, 1800.0));
  p.start_world(sc, {"--lease", "1.5"});
  p.start_bridge();
  std::vector<pid_t> agents;
  for (int r = 0; r < 6; ++r) agents.push_back(p.start_agent(r, {"--lease", "1.5"}));
  REQUIRE(p.wait_for_tick(100));
  const long killed_at = p.tick();
  kill(agents[3], SIGKILL);
  REQUIRE(p.wait(agents[3], 5) == 128 + SIGKILL);
  REQUIRE(p.wait_for_log("robot 3 lost at tick"));
  const std::string log = slurp(p.dir() / "world.log");
  const auto at = log.find("robot 3 lost at tick ");
  const long lost_at = std::stol(log.substr(at + std::string("robot 3 lost at tick ").size()));
  CHECK((lost_at - killed_at) * 0.1 <= 2.0);  // within 2 s of simulated stepping
  p.start_agent(3, {"--lease", "1.5"});
  const bool rejoined = p.wait_for_log("robot 3 rejoined");
  INFO("world log:\n" << slurp(p.dir() / "world.log") << "\nrestarted agent log:\n"
                       << slurp(p.dir() / "agent3-7.log") << slurp(p.dir() / "agent3-7.out"));
  REQUIRE(rejoined);
  REQUIRE(p.wait_world() == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 18000);
  REQUIRE(s["robots_lost"] == nlohmann::json::array({3}));
  // No tick is missing from the time series: one row per second, 0..1800.
  std::ifstream ts(p.dir() / "run" / "timeseries.csv");
  std::string line;
  std::getline(ts, line);
  int rows = 0;
  while (std::getline(ts, line)) {
    REQUIRE(std::stod(line.substr(0, line.find(','))) == Approx(rows));
    ++rows;
  }
  REQUIRE(rows == 1801);
}

TEST_CASE("a stopped agent makes the world step at the deadline and count the missed commands",
          "[distributed][faults]") {
  Processes p(34);
  const std::string sc = p.write("stop.yaml", small_scenario(4, 100.0, "clock: {step_deadline_s: 0.2}\n"));
  p.start_world(sc);
  p.start_bridge();
  std::vector<pid_t> agents;
  for (int r = 0; r < 4; ++r) agents.push_back(p.start_agent(r));
  REQUIRE(p.wait_for_tick(50));
  kill(agents[1], SIGSTOP);
  const long stopped_at = p.tick();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const long after = p.tick();
  kill(agents[1], SIGCONT);
  CHECK(after > stopped_at + 5);  // the world kept stepping without robot 1
  REQUIRE(p.wait_world() == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 1000);
  REQUIRE(s["missed_commands"].get<int>() >= 1);
}

TEST_CASE("an agent stopped across the end of the run still sees it end: the world waits for "
          "its live agents to leave",
          "[distributed][faults]") {
  Processes p(30);
  // 600 ticks; once robot 1's agent is stopped the world steps at the 20 ms deadline, and the
  // lease (5 s) outlasts the stop, so robot 1 is still live when the run ends.
  const std::string sc =
      p.write("end.yaml", small_scenario(3, 60.0, "clock: {step_deadline_s: 0.02}\n"));
  p.start_world(sc, {"--lease", "5"});
  p.start_bridge();
  std::vector<pid_t> agents;
  for (int r = 0; r < 3; ++r) agents.push_back(p.start_agent(r));
  REQUIRE(p.wait_for_tick(500));
  kill(agents[1], SIGSTOP);
  const bool finished = p.wait_for_log("finished 600 ticks");
  // Past the 300 ms for which the world used to stay: it had left when the agent went on,
  // which then waited for the end of a run that had ended until it was stopped.
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  kill(agents[1], SIGCONT);
  REQUIRE(finished);
  INFO(slurp(p.dir() / "agent1-2.log"));
  CHECK(p.wait(agents[1], 10) == 0);
  CHECK(slurp(p.dir() / "agent1-2.log").find("run finished after") != std::string::npos);
  REQUIRE(p.wait_world() == 0);
  CHECK(p.summary()["robots_lost"].empty());
}

TEST_CASE("a second agent with a live id is refused, and a NaN speed is counted as rejected",
          "[distributed][faults]") {
  Processes p(35);
  // Long enough for the second agent to be answered before the run ends: 3 agents now run
  // ~1500 ticks/s, and under the full suite's load 6000 ticks once ended first.
  const std::string sc = p.write("refuse.yaml", small_scenario(3, 3000.0));
  p.start_world(sc);
  p.start_bridge();
  p.start_agent(0);
  p.start_agent(1, {"--fault-nan-at-tick", "40"});
  p.start_agent(2);
  REQUIRE(p.wait_for_tick(20));
  const pid_t second = p.start_agent(2);
  REQUIRE(p.wait(second, 20) == 3);
  REQUIRE(p.wait_for_log("refused a second agent"));
  REQUIRE_THAT(slurp(p.dir() / "agent2-4.log"), Catch::Contains("already driven by a live agent"));
  REQUIRE(p.wait_world() == 0);
  const auto s = p.summary();
  REQUIRE(s["rejected_samples"]["non_finite_speed"] == 1);
  REQUIRE(s["robots_lost"].empty());
}

TEST_CASE("without the comm bridge the world goes on and counts the ticks without deliveries",
          "[distributed][faults]") {
  {
    Processes p(36);
    const std::string sc =
        p.write("bridge.yaml", small_scenario(4, 100.0, "clock: {step_deadline_s: 0.2}\n"));
    p.start_world(sc, {"--lease", "1.5"});
    const pid_t bridge = p.start_bridge();
    for (int r = 0; r < 4; ++r) p.start_agent(r, {"--lease", "1.5"});
    REQUIRE(p.wait_for_tick(100));
    kill(bridge, SIGKILL);
    REQUIRE(p.wait(bridge, 5) == 128 + SIGKILL);
    REQUIRE(p.wait_world() == 0);
    const auto s = p.summary();
    REQUIRE(s["ticks"] == 1000);
    REQUIRE(s["ticks_without_deliveries"].get<int>() >= 1);
    REQUIRE(s["ticks_without_deliveries"].get<int>() < 1000);
    REQUIRE(s["messages_delivered"].get<int>() > 0);
    CHECK(p.wait_for_log("the comm bridge went away", 1));
  }
  // The killed bridge still counted as a user of the world's discovery port, so Fast DDS left
  // its files when the world closed it, and `fastdds shm clean` does not see them (the port has
  // no reader's lock file): the test's cleanup removes them.
  const int discovery_port = swarm::idl::kDiscoveryPortBase + 36;
  CHECK_FALSE(fs::exists(swarm::idl::shared_memory_port_file(discovery_port)));
  CHECK_FALSE(fs::exists("/dev/shm/sem.fastrtps_port" + std::to_string(discovery_port) + "_mutex"));
}

TEST_CASE("agents and the bridge give up, saying so, when no world is heard for --give-up-after",
          "[distributed][faults]") {
  Processes p(46);
  const pid_t agent = p.start_agent(0, {"--give-up-after", "1.5"});
  const pid_t bridge = p.start_bridge({"--give-up-after", "1.5"});
  CHECK(p.wait(agent, 20) == 4);
  CHECK(p.wait(bridge, 20) == 4);
  CHECK(slurp(p.dir() / "bridge.log").find("giving up (--give-up-after)") != std::string::npos);
}

TEST_CASE("a realtime run is paced by the wall clock at its speed factor and uses the latest commands",
          "[distributed][realtime]") {
  Processes p(37);
  const std::string sc =
      p.write("realtime.yaml", small_scenario(3, 20.0, "clock: {mode: realtime, speed: 10}\n"));
  p.start_world(sc);
  p.start_bridge();
  for (int r = 0; r < 3; ++r) p.start_agent(r);
  REQUIRE(p.wait_world() == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 200);
  // 20 s simulated at 10x cannot take less than 2 s of wall time once running.
  REQUIRE(s["wall_time_s"].get<double>() - s["time_to_first_tick_s"].get<double>() >= 0.9 * 2.0);
  REQUIRE(s["distance_total_m"].get<double>() > 0.5);  // the robots moved on their commands
}

TEST_CASE("a restarted world is a new session: agents and bridge reset and the run is a fresh one",
          "[distributed][faults]") {
  Processes p(38);
  // The first world would run for a long time; it is killed early.
  const std::string first = p.write("first.yaml", small_scenario(4, 600.0));
  const std::string second = p.write("second.yaml", small_scenario(4, 30.0));
  const pid_t world = p.start_world(first);
  p.start_bridge();
  for (int r = 0; r < 4; ++r) p.start_agent(r);
  REQUIRE(p.wait_for_tick(50));
  kill(world, SIGKILL);
  REQUIRE(p.wait(world, 5) == 128 + SIGKILL);
  // The same agents and bridge serve the new world: they see a new session and start afresh.
  p.start_world(second, {}, "run2");
  const int rc = p.wait_world();
  INFO("second world log:\n" << slurp(p.dir() / "run2-world.log") << "\nagent 1 log:\n"
                              << slurp(p.dir() / "agent1-2.log"));
  REQUIRE(rc == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 300);
  REQUIRE(s["missed_commands"] == 0);
  REQUIRE(s["ticks_without_deliveries"] == 0);
  REQUIRE(s["robots_lost"].empty());
  // A fresh session: the same run as an uninterrupted one of the second scenario.
  CHECK(s["trajectory_hash"] == read_json(p.run_in_process(second) / "summary.json")["trajectory_hash"]);
}

namespace {

// A process that maps the world's shared-memory ports (its user-data port, which every agent's
// commands go to, its discovery-metatraffic port and its discovery server's port), locks every
// free process-shared mutex Fast DDS keeps in them, as an agent killed inside a write to the
// world does, and is then killed. Returns how many it held.
int die_holding_the_worlds_port_locks(int domain) {
  namespace idl = swarm::idl;
  const int meta = idl::metatraffic_port(domain, idl::kWorldParticipantId);
  int ready[2];
  REQUIRE(::pipe(ready) == 0);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    int held = 0;
    for (const int port : {meta + 1, meta, idl::kDiscoveryPortBase + domain}) {
      const int fd = ::open(idl::shared_memory_port_file(port).c_str(), O_RDWR);
      struct stat st {};
      if (fd < 0 || ::fstat(fd, &st) != 0) continue;
      void* base = ::mmap(nullptr, st.st_size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
      if (base == MAP_FAILED) continue;
      // The port's node (its queue's mutex, its condition's list mutex) is near the start.
      const std::size_t scan = std::min<std::size_t>(st.st_size, 64 * 1024);
      for (std::size_t off = 0; off + sizeof(pthread_mutex_t) <= scan; off += 8) {
        auto* m = reinterpret_cast<pthread_mutex_t*>(static_cast<char*>(base) + off);
        const auto& d = m->__data;
        const bool free_shared_mutex = d.__kind == 128 && d.__lock == 0 && d.__count == 0 &&
                                       d.__owner == 0 && d.__nusers == 0 && d.__spins == 0 &&
                                       d.__list.__prev == nullptr && d.__list.__next == nullptr;
        if (free_shared_mutex && ::pthread_mutex_trylock(m) == 0) ++held;
      }
    }
    if (::write(ready[1], &held, sizeof held) != sizeof held) ::_exit(1);
    for (;;) ::pause();
  }
  int held = 0;
  REQUIRE(::read(ready[0], &held, sizeof held) == sizeof held);
  ::close(ready[0]);
  ::close(ready[1]);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  return held;
}

}  // namespace

TEST_CASE("a world that stalls loses no robot: a process that died holding its ports' locks, and a world stopped for 5 s",
          "[distributed][faults][stall]") {
  Processes p(48);
  const std::string sc = p.write("stall.yaml", small_scenario(6, 300.0));
  p.start_world(sc);
  p.start_bridge();
  for (int r = 0; r < 6; ++r) p.start_agent(r);
  REQUIRE(p.wait_for_tick(100));
  SECTION("a dead process holds the locks of the world's shared-memory ports") {
    // Without the take-over every lock of those ports waited 1 s and failed, the world's ports
    // were re-created under it, and it heard nobody: every robot was lost.
    CHECK(die_holding_the_worlds_port_locks(48) >= 3);
    REQUIRE(p.wait_world() == 0);
    CHECK(slurp(p.dir() / "world.log").find("took over a shared-memory lock") != std::string::npos);
  }
  SECTION("the world's process is stopped for 5 s") {
    // Without following the world's process, agents and bridge took the silent world for dead
    // after 3 s and replaced their participants, whose Fast DDS found the stopped world's ports
    // frozen and re-created them: the world then heard nobody.
    const long stopped_at = p.tick();
    ::kill(p.world_pid(), SIGSTOP);
    std::this_thread::sleep_for(std::chrono::seconds(5));
    ::kill(p.world_pid(), SIGCONT);
    REQUIRE(p.wait_world() == 0);
    CHECK(p.tick() > stopped_at);
    CHECK(slurp(p.dir() / "agent0-1.log").find("but its process lives: waiting for it") !=
          std::string::npos);
    CHECK(slurp(p.dir() / "bridge.log").find("the world is heard again") != std::string::npos);
  }
  const auto s = p.summary();
  INFO("world log:\n" << slurp(p.dir() / "world.log"));
  CHECK(s["ticks"] == 3000);
  CHECK(s["robots_lost"].empty());
  CHECK(s["robots_rejoined"].empty());
}

TEST_CASE("agents killed by the dozen at once make no live robot lost, in a few rounds",
          "[distributed][faults][mass_kill]") {
  // The fault, smaller: 40 agents, 16 killed together mid-run; tools/bench_mass_kill.sh
  // repeats it at 50 agents for the rate.
  constexpr int kRobots = 40, kKilled = 16, kRounds = 3;
  const std::string scenario = std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml";
  for (int round = 0; round < kRounds; ++round) {
    Processes p(47);
    p.start_world(scenario, {"--set", "robots.count=" + std::to_string(kRobots), "--set",
                             "duration_s=40", "--seed", std::to_string(round + 1)});
    p.start_bridge();
    std::vector<pid_t> agents;
    for (int r = 0; r < kRobots; ++r) agents.push_back(p.start_agent(r));
    REQUIRE(p.wait_for_tick(100));
    std::set<int> killed;
    for (int k = 0; k < kKilled; ++k) killed.insert((k * 5 + round * 3) % kRobots);
    for (int r : killed) ::kill(agents[r], SIGKILL);
    REQUIRE(p.wait_world() == 0);
    const auto s = p.summary();
    std::set<int> lost;
    for (const auto& r : s["robots_lost"]) lost.insert(r.get<int>());
    std::vector<int> false_losses;
    std::set_difference(lost.begin(), lost.end(), killed.begin(), killed.end(),
                        std::back_inserter(false_losses));
    INFO("round " << round << ": lost " << s["robots_lost"].dump() << "\nworld log:\n"
                  << slurp(p.dir() / "world.log"));
    CHECK(false_losses.empty());
    CHECK(lost == killed);
    CHECK(s["ticks"] == 400);
  }
}
