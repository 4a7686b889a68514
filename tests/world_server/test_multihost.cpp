// A distributed run across two hosts: two network namespaces of our own, joined by a veth pair,
// stand for the world's host and the agents' host. The processes then talk over UDP (they share
// no loopback), with reliable streams. Where the kernel has netem, the link also delays every
// packet and drops 1 % of them. Needs root (to make namespaces); without it the test is
// reported skipped (exit code 77), not passed.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "../support/processes.h"

using namespace swarm_test;

namespace {

constexpr int kSkipped = 77;  // CTest's SKIP_RETURN_CODE for this executable

// Runs a shell command quietly; true if it succeeded.
bool sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

// Two "hosts" named after this process: each a network namespace of its own (addresses
// 10.213.0.1 for a and 10.213.0.2 for b, on a veth pair that delays every packet and drops 1 %
// of them if the kernel has netem) and a mount namespace with a /dev/shm of its own, since two
// hosts share no shared memory either. Removed, with everything in them, when this object goes.
class TwoHosts {
 public:
  TwoHosts() : tag_("swarmsim_test" + std::to_string(getpid())), dir_("/run/" + tag_) {
    remove();
    ok_ = sh("mkdir -p " + dir_) &&
          // A persistent mount namespace is bound to a file on a private mount.
          sh("mount --bind " + dir_ + " " + dir_) && sh("mount --make-private " + dir_) &&
          // Made in the host's namespace (without addresses) and moved at once, under names of
          // this process's own; inside the namespaces they are renamed veth_a and veth_b.
          sh("ip link add " + link("a") + " type veth peer name " + link("b"));
    for (const char* host : {"a", "b"}) {
      const std::string ns = tag_ + host, mnt = dir_ + "/" + host + ".mnt";
      const std::string dev = std::string("veth_") + host;
      ok_ = ok_ && sh("ip netns add " + ns) && sh("ip link set " + link(host) + " netns " + ns) &&
            sh("ip -n " + ns + " link set " + link(host) + " name " + dev) &&
            sh("ip -n " + ns + " addr add " + address(host) + "/24 dev " + dev) &&
            sh("ip -n " + ns + " link set lo up") && sh("ip -n " + ns + " link set " + dev + " up") &&
            sh("touch " + mnt) &&
            sh("unshare --mount=" + mnt + " --propagation private mount -t tmpfs -o size=512m tmpfs /dev/shm");
      lossy_ends_ += ok_ && sh("tc -n " + ns + " qdisc add dev " + dev + " root netem delay 2ms loss 1%");
    }
  }
  ~TwoHosts() { remove(); }
  TwoHosts(const TwoHosts&) = delete;
  TwoHosts& operator=(const TwoHosts&) = delete;

  bool ok() const { return ok_; }
  // Whether both ends of the link delay and drop packets (the kernel has netem).
  bool lossy() const { return lossy_ends_ == 2; }
  void remove() const {
    for (const char* host : {"a", "b"}) {
      sh("umount " + dir_ + "/" + host + ".mnt");
      sh("ip netns del " + tag_ + host);  // and its end of the veth pair, so both ends
    }
    sh("ip link del " + link("a"));  // if it was never moved into a namespace
    sh("umount " + dir_);
    sh("rm -rf " + dir_);
  }
  static std::string address(const std::string& host) { return host == "a" ? "10.213.0.1" : "10.213.0.2"; }
  // The command prefix that runs a process on `host` ("a" or "b").
  std::vector<std::string> on(const std::string& host) const {
    return {"nsenter", "--net=/run/netns/" + tag_ + host, "--mount=" + dir_ + "/" + host + ".mnt", "--"};
  }
  // Bytes host b received over the link so far.
  long long received_by_b() const {
    FILE* f = popen(("ip netns exec " + tag_ + "b cat /sys/class/net/veth_b/statistics/rx_bytes").c_str(), "r");
    long long bytes = -1;
    if (f) {
      if (std::fscanf(f, "%lld", &bytes) != 1) bytes = -1;
      pclose(f);
    }
    return bytes;
  }

 private:
  // The name of host `host`'s end of the link while it is in the host's namespace.
  std::string link(const std::string& host) const { return "swt" + std::to_string(getpid()) + host; }
  std::string tag_, dir_;
  bool ok_ = false;
  int lossy_ends_ = 0;
};

}  // namespace

TEST_CASE("a run across two hosts (network namespaces, over UDP) is the same run as in process",
          "[distributed][multihost]") {
  if (geteuid() != 0 || !sh("ip -V") || !sh("tc -V")) {
    std::printf("skipped: making network namespaces needs root and iproute2 (ip, tc)\n");
    std::exit(kSkipped);
  }
  TwoHosts hosts;
  if (!hosts.ok()) {
    hosts.remove();
    std::printf("skipped: cannot make two hosts here (network and mount namespaces, tmpfs)\n");
    std::exit(kSkipped);
  }
  if (!hosts.lossy()) WARN("no netem in this kernel: the link between the hosts loses nothing");
  Processes p(39);
  const std::string sc = p.write("two_hosts.yaml", small_scenario(4, 10.0));
  // The world (also the discovery server) and the bridge on host a, the agents on host b.
  const std::string world = TwoHosts::address("a");
  p.run_under(hosts.on("a"));
  p.start_world(sc, {"--listen", world});
  p.start_bridge({"--discovery", world});
  p.run_under(hosts.on("b"));
  for (int r = 0; r < 4; ++r) p.start_agent(r, {"--discovery", world});
  const int rc = p.wait_world();
  INFO("world log:\n" << slurp(p.dir() / "world.log") << "\nagent 0 log:\n"
                      << slurp(p.dir() / "agent0-1.log"));
  REQUIRE(rc == 0);
  const auto s = p.summary();
  REQUIRE(s["ticks"] == 100);
  // Lost packets (with netem) were repaired by the reliable streams, not stepped over.
  CHECK(s["missed_commands"] == 0);
  CHECK(s["ticks_without_deliveries"] == 0);
  CHECK(s["robots_lost"].empty());
  // The frames went over the link, not through shared memory: host b received 467 kB in this
  // run as written (400 frames and the rest), a run's discovery traffic alone is far less.
  CHECK(hosts.received_by_b() > 100 * 1000);
  CHECK(s["trajectory_hash"] == read_json(p.run_in_process(sc) / "summary.json")["trajectory_hash"]);
}
