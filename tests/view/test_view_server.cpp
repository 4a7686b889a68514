// The viewer's HTTP side (docs/viewer.md, "HTTP endpoints"): slow replay streams cannot take
// every worker (past kMaxStreams in all and kMaxStreamsPerClient from one address they are
// answered 503, and the page and the API are served meanwhile), and query values that are not
// numbers of their kind are answered 400 saying which.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "swarm/view/recording.h"
#include "swarm/view/view_command.h"
#include "swarm/scenario/scenario.h"
#include "swarm/run/simulation.h"

namespace fs = std::filesystem;
using namespace swarm;
using namespace swarm::view;

namespace {

// A recorded 12-robot, 3 s run (30 ticks): at speed 0.01 its replay lasts 300 s. Made once per
// test process, removed when it ends.
const std::string& recorded_run() {
  struct Run {
    fs::path dir = fs::temp_directory_path() / ("swarm-view-server-test-" + std::to_string(::getpid()));
    Run() {
      const Scenario sc = load_scenario(std::string(SWARM_SOURCE_DIR) + "/scenarios/random_walk.yaml",
                                        {"robots.count=12", "duration_s=3", "seed=4"});
      RunOptions opt;
      opt.out_dir = dir.string();
      opt.record = true;
      run_in_process(sc, opt);
    }
    ~Run() { fs::remove_all(dir); }
  };
  static const Run run;
  static const std::string dir = run.dir.string();
  return dir;
}

// A viewer serving the recorded run on a free loopback port, stopped at the end of the test.
struct Served {
  std::unique_ptr<FrameSource> source = open_recording(recorded_run());
  ViewServer server{*source, web_dir(), "127.0.0.1", 0};
  std::thread thread{[this] { server.serve(); }};
  ~Served() {
    server.stop();
    thread.join();
  }
};

// A connection to the viewer from the loopback address `from` (127.0.0.X: a client of its
// own), reads timing out after 20 s.
struct Connection {
  int fd = -1;
  Connection(const std::string& from, int port) {
    fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    REQUIRE(fd >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    REQUIRE(::inet_pton(AF_INET, from.c_str(), &a.sin_addr) == 1);
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<std::uint16_t>(port));
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) == 0);
    timeval tv{20, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Connection() { close(); }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  Connection(Connection&& o) noexcept : fd(o.fd) { o.fd = -1; }
  void close() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
  // Sends GET `path`; reads the status line and headers, and for an answer that is not a stream
  // its body up to the end of the connection. "" when nothing came before the timeout.
  std::string get(const std::string& path) {
    const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    REQUIRE(::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(req.size()));
    std::string got;
    char buf[4096];
    while (true) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      got.append(buf, static_cast<std::size_t>(n));
      const auto head = got.find("\r\n\r\n");
      if (head != std::string::npos && got.find("text/event-stream") < head) break;
    }
    return got;
  }
};

int status_of(const std::string& answer) {
  return answer.rfind("HTTP/1.1 ", 0) == 0 ? std::stoi(answer.substr(9, 3)) : 0;
}

std::string client(int k) { return "127.0.0." + std::to_string(k); }

}  // namespace

TEST_CASE("slow replay streams cannot starve the viewer: past their bounds they are answered 503, "
          "and the page and the API are served",
          "[view][http]") {
  Served s;
  const int port = s.server.port();
  const std::string slow = "/api/stream?speed=0.01";
  std::vector<Connection> streams;
  for (std::size_t k = 0; k < kMaxStreams; ++k) {  // each from an address of its own
    streams.emplace_back(client(10 + static_cast<int>(k)), port);
    CHECK(status_of(streams.back().get(slow)) == 200);
  }
  // Every stream place is taken: the API and the page are served all the same.
  const std::string info = Connection(client(1), port).get("/api/info");
  CHECK(status_of(info) == 200);
  CHECK_THAT(info, Catch::Contains("\"ticks_total\":30"));
  CHECK(status_of(Connection(client(1), port).get("/")) == 200);
  CHECK(status_of(Connection(client(1), port).get("/api/frame?tick=5")) == 200);
  // One stream more is answered 503, saying why.
  const std::string full = Connection(client(50), port).get(slow);
  CHECK(status_of(full) == 503);
  CHECK_THAT(full, Catch::Contains("at most " + std::to_string(kMaxStreams) + " streams"));
  // Pages that went away give their places back (noticed within a second or two).
  streams.clear();
  int status = 0;
  for (int attempt = 0; attempt < 100 && status != 200; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    Connection c(client(51), port);
    status = status_of(c.get(slow));
  }
  CHECK(status == 200);

  // From one address at most kMaxStreamsPerClient; another address still gets one.
  for (std::size_t k = 0; k < kMaxStreamsPerClient; ++k) {
    streams.emplace_back(client(70), port);
    CHECK(status_of(streams.back().get(slow)) == 200);
  }
  const std::string mine = Connection(client(70), port).get(slow);
  CHECK(status_of(mine) == 503);
  CHECK_THAT(mine, Catch::Contains("to one address (127.0.0.70)"));
  streams.emplace_back(client(71), port);
  CHECK(status_of(streams.back().get(slow)) == 200);
}

TEST_CASE("query values that are not numbers of their kind are answered 400 saying which",
          "[view][http]") {
  Served s;
  const int port = s.server.port();
  for (const char* path : {"/api/frame?number=1e300", "/api/frame?number=-2", "/api/frame?number=1.5",
                           "/api/frame?number=99999999999", "/api/frame?tick=-1",
                           "/api/frame?tick=99999999999999999999", "/api/frame?tick=abc",
                           "/api/frame?tick=", "/api/timeseries?from=x", "/api/stream?speed=0",
                           "/api/stream?speed=nan", "/api/stream?speed=-1", "/api/stream?number=1e300",
                           "/api/stream?from=1e3"}) {
    INFO(path);
    const std::string answer = Connection(client(1), port).get(path);
    CHECK(status_of(answer) == 400);
    const std::string query = std::string(path).substr(std::string(path).find('?') + 1);
    CHECK_THAT(answer, Catch::Contains("\"error\":\"" + query + ":"));
  }
  for (const char* path : {"/api/frame?tick=3&number=-1", "/api/frame?number=0", "/api/frame?tick=1000",
                           "/api/timeseries?from=1"}) {
    INFO(path);
    CHECK(status_of(Connection(client(1), port).get(path)) == 200);
  }
}
