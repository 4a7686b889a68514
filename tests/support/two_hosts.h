#pragma once
// Two "hosts" for the multi-host tests (test_multihost, test_launch_hosts): network namespaces
// of this process's own, each with a /dev/shm of its own (two hosts share no shared memory
// either), joined by a link that delays and drops packets. Needs root; see
// TwoHosts::skip_unless_possible().

#include <fcntl.h>
#include <linux/if.h>
#include <linux/if_tun.h>
#include <poll.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace swarm_test {

/// CTest's SKIP_RETURN_CODE for the test executables.
constexpr int kSkipped = 77;

/// Runs a shell command quietly; true if it succeeded.
inline bool sh(const std::string& cmd) {
  return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0;
}

/// A link made in user space, for kernels without netem (sch_netem): a TUN device in each of
/// two network namespaces, and a thread that carries every IP packet from one to the other
/// `delay` later, dropping each with probability `loss` (a seeded stream), both ways.
class RelayLink {
 public:
  /// TUN devices `dev_a` in namespace `ns_a` and `dev_b` in `ns_b` (both not yet up).
  RelayLink(const std::string& ns_a, const std::string& dev_a, const std::string& ns_b,
            const std::string& dev_b, std::chrono::microseconds delay, double loss)
      : delay_(delay), loss_(loss) {
    const int home = open("/proc/self/ns/net", O_RDONLY | O_CLOEXEC);
    if (home < 0) return;
    fd_[0] = open_tun(ns_a, dev_a);
    fd_[1] = open_tun(ns_b, dev_b);
    if (setns(home, CLONE_NEWNET) != 0) std::abort();  // this thread must come home
    close(home);
    if (ok()) thread_ = std::thread([this] { run(); });
  }
  ~RelayLink() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    for (int fd : fd_) {
      if (fd >= 0) close(fd);  // and the device goes
    }
  }
  RelayLink(const RelayLink&) = delete;
  RelayLink& operator=(const RelayLink&) = delete;
  bool ok() const { return fd_[0] >= 0 && fd_[1] >= 0; }

 private:
  struct Packet {
    std::chrono::steady_clock::time_point due;
    std::vector<char> bytes;
  };

  // A TUN device made in namespace `ns` (this thread enters it; the caller brings it back).
  static int open_tun(const std::string& ns, const std::string& dev) {
    const int nsfd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
    if (nsfd < 0) return -1;
    const bool in = setns(nsfd, CLONE_NEWNET) == 0;
    close(nsfd);
    if (!in) return -1;
    const int fd = open("/dev/net/tun", O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return -1;
    ifreq ifr{};
    ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
    std::strncpy(ifr.ifr_name, dev.c_str(), IFNAMSIZ - 1);
    if (ioctl(fd, TUNSETIFF, &ifr) != 0) {
      close(fd);
      return -1;
    }
    return fd;
  }

  void run() {
    std::mt19937_64 random(20);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::deque<Packet> queue[2];  // queue[i]: read from fd_[i], to be written to the other
    std::vector<char> buf(65536);
    while (!stop_) {
      const auto now = std::chrono::steady_clock::now();
      int wait_ms = 5;
      for (int i = 0; i < 2; ++i) {
        while (!queue[i].empty() && queue[i].front().due <= now) {
          const auto& p = queue[i].front().bytes;
          if (write(fd_[1 - i], p.data(), p.size()) < 0) {
            // the other end is not up yet, or its queue is full: a lost packet
          }
          queue[i].pop_front();
        }
        if (!queue[i].empty()) {
          const auto left =
              std::chrono::duration_cast<std::chrono::milliseconds>(queue[i].front().due - now);
          wait_ms = std::max(0, std::min<int>(wait_ms, static_cast<int>(left.count())));
        }
      }
      pollfd fds[2] = {{fd_[0], POLLIN, 0}, {fd_[1], POLLIN, 0}};
      if (poll(fds, 2, wait_ms) <= 0) continue;
      for (int i = 0; i < 2; ++i) {
        if (!(fds[i].revents & POLLIN)) continue;
        for (ssize_t n; (n = read(fd_[i], buf.data(), buf.size())) > 0;) {
          if (uniform(random) < loss_) continue;
          queue[i].push_back({std::chrono::steady_clock::now() + delay_,
                              std::vector<char>(buf.begin(), buf.begin() + n)});
        }
      }
    }
  }

  std::chrono::microseconds delay_;
  double loss_;
  int fd_[2] = {-1, -1};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// Hosts "a" (10.213.0.1) and "b" (10.213.0.2), named after this process, whose link delays
/// every packet by `delay_ms` and drops `loss_percent` % of them, each way: a veth pair with
/// tc netem on both ends where the kernel has netem, else a RelayLink. Everything made is
/// removed when this object goes, or when construction fails.
class TwoHosts {
 public:
  TwoHosts(double delay_ms, double loss_percent)
      : tag_("swarmsim_test" + std::to_string(getpid())), dir_("/run/" + tag_) {
    remove();
    ok_ = sh("mkdir -p " + dir_) &&
          // A persistent mount namespace is bound to a file on a private mount.
          sh("mount --bind " + dir_ + " " + dir_) && sh("mount --make-private " + dir_);
    for (const char* host : {"a", "b"}) {
      const std::string mnt = dir_ + "/" + host + ".mnt";
      ok_ = ok_ && sh("ip netns add " + ns(host)) && sh("ip -n " + ns(host) + " link set lo up") &&
            sh("touch " + mnt) &&
            sh("unshare --mount=" + mnt +
               " --propagation private mount -t tmpfs -o size=512m tmpfs /dev/shm");
    }
    // Made in the host's namespace (without addresses) and moved at once, under names of this
    // process's own; inside the namespaces they are renamed veth_a and veth_b.
    ok_ = ok_ && sh("ip link add " + link("a") + " type veth peer name " + link("b"));
    char netem[100];
    std::snprintf(netem, sizeof netem, "netem delay %gms loss %g%%", delay_ms, loss_percent);
    int lossy_ends = 0;
    for (const char* host : {"a", "b"}) {
      ok_ = ok_ && sh("ip link set " + link(host) + " netns " + ns(host)) &&
            sh("ip -n " + ns(host) + " link set " + link(host) + " name " + dev(host));
      lossy_ends +=
          ok_ && sh("tc -n " + ns(host) + " qdisc add dev " + dev(host) + " root " + netem);
    }
    if (ok_ && lossy_ends < 2) {
      // No netem here: the veth pair goes (deleting one end deletes both), a relay replaces it.
      sh("ip -n " + ns("a") + " link del " + dev("a"));
      relayed_ = true;
      relay_ = std::make_unique<RelayLink>(
          ns("a"), dev("a"), ns("b"), dev("b"),
          std::chrono::microseconds(static_cast<long long>(delay_ms * 1000)), loss_percent / 100);
      ok_ = relay_->ok();
    }
    for (const char* host : {"a", "b"}) {
      ok_ = ok_ &&
            sh("ip -n " + ns(host) + " addr add " + address(host) + "/24 dev " + dev(host)) &&
            sh("ip -n " + ns(host) + " link set " + dev(host) + " up");
    }
    if (!ok_) {
      relay_.reset();
      remove();
    }
  }
  ~TwoHosts() {
    relay_.reset();
    remove();
  }
  TwoHosts(const TwoHosts&) = delete;
  TwoHosts& operator=(const TwoHosts&) = delete;

  /// Exits the test executable with kSkipped, saying why, unless this process may make
  /// namespaces (root, iproute2).
  static void skip_unless_possible() {
    if (geteuid() != 0 || !sh("ip -V") || !sh("tc -V")) {
      std::printf("skipped: making network namespaces needs root and iproute2 (ip, tc)\n");
      std::exit(kSkipped);
    }
  }
  /// Exits with kSkipped unless both hosts and their link were made.
  void skip_unless_ok() const {
    if (!ok_) {
      std::printf(
          "skipped: cannot make two hosts here (network and mount namespaces, tmpfs, "
          "veth, and netem or TUN devices)\n");
      std::exit(kSkipped);
    }
  }

  bool ok() const { return ok_; }
  /// Whether the link is the user-space relay (the kernel has no netem).
  bool relayed() const { return relayed_; }
  void remove() const {
    for (const char* host : {"a", "b"}) {
      sh("umount " + dir_ + "/" + host + ".mnt");
      sh("ip netns del " + ns(host));  // and its end of the veth pair, so both ends
    }
    sh("ip link del " + link("a"));  // if it was never moved into a namespace
    sh("umount " + dir_);
    sh("rm -rf " + dir_);
  }
  static std::string address(const std::string& host) {
    return host == "a" ? "10.213.0.1" : "10.213.0.2";
  }
  /// The command prefix that runs a process on `host` ("a" or "b").
  std::vector<std::string> on(const std::string& host) const {
    return {"nsenter", "--net=/run/netns/" + ns(host), "--mount=" + dir_ + "/" + host + ".mnt",
            "--"};
  }
  /// Bytes host b received over the link so far.
  long long received_by_b() const {
    FILE* f = popen(
        ("ip netns exec " + ns("b") + " cat /sys/class/net/" + dev("b") + "/statistics/rx_bytes")
            .c_str(),
        "r");
    long long bytes = -1;
    if (f) {
      if (std::fscanf(f, "%lld", &bytes) != 1) bytes = -1;
      pclose(f);
    }
    return bytes;
  }

 private:
  std::string ns(const std::string& host) const { return tag_ + host; }
  // The link's device on `host`, inside the host's namespace.
  static std::string dev(const std::string& host) { return "link_" + host; }
  // The name of host `host`'s end of the veth pair while it is in this machine's namespace.
  std::string link(const std::string& host) const {
    return "swt" + std::to_string(getpid()) + host;
  }
  std::string tag_, dir_;
  bool ok_ = false;
  bool relayed_ = false;
  std::unique_ptr<RelayLink> relay_;
};

}  // namespace swarm_test
