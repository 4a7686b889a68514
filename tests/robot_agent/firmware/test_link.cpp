// The wire protocol's carriers (a pseudo-terminal, UDP), the link sessions' rules, the
// firmware's check of a configuration, and the hardware backend's refusal on a machine that is
// not a robot.

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>

#include "swarm/firmware/firmware.h"
#include "swarm/firmware/link.h"
#include "swarm/firmware/link_session.h"

using namespace swarm;
using namespace swarm::wire;

namespace {

// Receives on `link` until a message comes (at most ~2 s).
std::optional<Message> receive(Link& link) {
  for (int i = 0; i < 20; ++i) {
    if (auto m = link.receive(100)) return m;
  }
  return std::nullopt;
}

Config config_for(const std::string& controller) {
  Config c;
  c.robot_id = 2;
  c.controller = controller;
  c.params_json = "{}";
  c.params_hash = params_hash(nlohmann::json::object());
  c.spec = default_robot_spec(RobotKind::kMarxbot);
  return c;
}

}  // namespace

TEST_CASE("a pty link carries messages both ways and tells when its firmware end is gone", "[link]") {
  const std::string path = "/tmp/swarm-test-link-" + std::to_string(getpid()) + ".pty";
  {
    auto gateway = open_link("pty:" + path, LinkEnd::kGateway);
    REQUIRE(std::filesystem::is_symlink(path));
    CHECK_FALSE(gateway->peer_present());
    {
      auto firmware = open_link("serial:" + path, LinkEnd::kFirmware);
      CHECK(gateway->peer_present());
      REQUIRE(firmware->send(Message{0, 0, Hello{wire::kAnyRobot, "marxbot", "", 0, 42}}));
      auto hello = receive(*gateway);
      REQUIRE(hello);
      CHECK(std::get<Hello>(hello->body).firmware_session == 42);
      SensorFrame f;
      f.robot_id = 2;
      f.tick = 7;
      f.proximity.resize(24);
      REQUIRE(gateway->send(Message{0, 7, f}));
      auto frame = receive(*firmware);
      REQUIRE(frame);
      CHECK(std::get<SensorFrame>(frame->body).tick == 7);
      CHECK(std::get<SensorFrame>(frame->body).proximity.size() == 24);
    }
    // The firmware closed its end.
    CHECK_FALSE(gateway->peer_present());
    // A new firmware opens the same path; what the gateway sent meanwhile is flushed.
    gateway->send(Message{0, 8, SensorFrame{}});  // nobody reads it
    auto again = open_link("serial:" + path, LinkEnd::kFirmware);
    CHECK(gateway->peer_present());
    CHECK_FALSE(again->receive(200));
    REQUIRE(again->send(Message{0, 0, Hello{}}));
    CHECK(receive(*gateway));
    CHECK(gateway->rejected().empty());
  }
  CHECK_FALSE(std::filesystem::exists(std::filesystem::symlink_status(path)));  // removed
}

TEST_CASE("a udp link: the gateway answers where the firmware's messages come from", "[link]") {
  const std::string port = std::to_string(47000 + getpid() % 1000);
  auto gateway = open_link("udp:127.0.0.1:" + port, LinkEnd::kGateway);
  auto firmware = open_link("udp:127.0.0.1:" + port, LinkEnd::kFirmware);
  CHECK_FALSE(gateway->peer_present());  // nobody heard yet
  REQUIRE(firmware->send(Message{0, 0, Hello{}}));
  REQUIRE(receive(*gateway));
  CHECK(gateway->peer_present());
  REQUIRE(gateway->send(Message{0, 0, config_for("random_walk")}));
  auto c = receive(*firmware);
  REQUIRE(c);
  CHECK(std::get<Config>(c->body).controller == "random_walk");
  // A corrupted datagram is counted, not taken.
  auto bad = encode(Message{5, 0, Ready{}});
  bad[kHeaderBytes] ^= 1;
  REQUIRE(firmware->send_raw(bad));
  REQUIRE(firmware->send(Message{0, 0, Ready{}}));
  auto r = receive(*gateway);
  REQUIRE(r);
  CHECK(r->type() == MessageType::kReady);
  CHECK(gateway->rejected().at("wire_bad_crc") == 1);
}

TEST_CASE("a gateway serves one firmware at a time: a second one is refused while the first is "
          "heard, one of another gateway session never, a silent one is replaced",
          "[link][faults]") {
  using Kind = GatewaySession::HelloKind;
  const auto t0 = GatewaySession::Clock::now();
  GatewaySession g(0xA11CE);
  const Hello first{kAnyRobot, "", "", 0, 1, 0};
  CHECK(g.classify(first, t0) == Kind::kNew);
  g.serve(first, t0);
  const Hello answer = g.answer(first, 3, "marxbot", "random_walk", 99);
  CHECK(answer.firmware_session == 1);
  CHECK(answer.link_nonce == 0xA11CE);
  CHECK(answer.robot_id == 3);
  // The served firmware again, now with the nonce it was given.
  Hello again = first;
  again.link_nonce = 0xA11CE;
  CHECK(g.classify(again, t0 + std::chrono::seconds(1)) == Kind::kAgain);
  // Another firmware while the first is heard: refused, with or without this gateway's nonce.
  const Hello second{kAnyRobot, "", "", 0, 2, 0};
  g.heard(t0 + std::chrono::seconds(2));
  CHECK(g.classify(second, t0 + std::chrono::seconds(4)) == Kind::kSecond);
  Hello second_with_nonce = second;
  second_with_nonce.link_nonce = 0xA11CE;
  CHECK(g.classify(second_with_nonce, t0 + std::chrono::seconds(4)) == Kind::kSecond);
  // A firmware answered by another gateway session (a killed gateway's, its path reused): never
  // served, even with nobody else on the link.
  const Hello stale{kAnyRobot, "", "", 0, 5, 0xB0B};
  CHECK(g.classify(stale, t0 + std::chrono::seconds(4)) == Kind::kStale);
  // The first one silent for kFirmwareSilence: taken for gone, the second one is served.
  const auto later = t0 + std::chrono::seconds(2) + kFirmwareSilence + std::chrono::milliseconds(1);
  CHECK(g.silent(later));
  CHECK(g.classify(second, later) == Kind::kNew);
  CHECK(g.classify(stale, later) == Kind::kStale);
  g.gone();
  CHECK_FALSE(g.serving());
  CHECK(g.firmware_session() == 0);
  CHECK(g.classify(stale, later) == Kind::kStale);
  CHECK(g.classify(second, later) == Kind::kNew);
}

TEST_CASE("a firmware stays with the gateway session that first answered it and gives up when its "
          "link leads to another",
          "[link][faults]") {
  FirmwareSession f(7);
  CHECK(f.link_nonce() == 0);
  // An answer to another firmware before its own: nothing to it.
  CHECK(f.on_gateway_hello(Hello{3, "", "", 0, 8, 0xA11CE}).empty());
  CHECK(f.link_nonce() == 0);
  CHECK(f.on_gateway_hello(Hello{3, "", "", 0, 7, 0xA11CE}).empty());
  CHECK(f.link_nonce() == 0xA11CE);
  CHECK(f.on_gateway_hello(Hello{3, "", "", 0, 7, 0xA11CE}).empty());
  CHECK(f.on_gateway_hello(Hello{3, "", "", 0, 8, 0xA11CE}).empty());  // its gateway, to another
  // Another gateway session, answering this firmware or any other: the link's identity changed.
  CHECK_THAT(f.on_gateway_hello(Hello{3, "", "", 0, 7, 0xB0B}),
             Catch::Contains("another gateway session"));
  CHECK_THAT(f.on_gateway_hello(Hello{3, "", "", 0, 9, 0xB0B}),
             Catch::Contains("another gateway session"));
  CHECK(f.link_nonce() == 0xA11CE);  // still bound to the first
  CHECK(random_nonce() != 0);
}

TEST_CASE("a udp link is bound to its firmware's and its gateway's addresses: a datagram from "
          "anywhere else, a bye among them, is dropped and counted",
          "[link][faults]") {
  const std::string port = std::to_string(48000 + getpid() % 1000);
  auto gateway = open_link("udp:127.0.0.1:" + port, LinkEnd::kGateway);
  auto firmware = open_link("udp:127.0.0.1:" + port, LinkEnd::kFirmware);
  REQUIRE(firmware->send(Message{0, 0, Hello{kAnyRobot, "", "", 0, 1, 0}}));
  REQUIRE(receive(*gateway));
  gateway->bind_peer();  // the gateway took the hello
  const std::string firmware_address = gateway->describe_peer();
  REQUIRE(firmware_address.rfind("127.0.0.1:", 0) == 0);
  // Another process on the machine sends byes to both ends.
  const int rogue = ::socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(rogue >= 0);
  const auto send_to = [&](const std::string& address, const Message& m) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(std::stoi(address.substr(address.rfind(':') + 1))));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    const auto bytes = encode(m);
    REQUIRE(::sendto(rogue, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&a),
                     sizeof a) == static_cast<ssize_t>(bytes.size()));
  };
  const Message bye{1000, 0, Bye{ByeReason::kFinished, "forged"}};
  send_to("127.0.0.1:" + port, bye);
  send_to(firmware_address, bye);
  // Neither end takes it; the real messages still come through, in order, and go back to the
  // firmware (the gateway did not re-point to the rogue).
  REQUIRE(firmware->send(Message{0, 0, Ready{1, 0}}));
  auto r = receive(*gateway);
  REQUIRE(r);
  CHECK(r->type() == MessageType::kReady);
  CHECK(gateway->rejected().at("wire_foreign_sender") == 1);
  CHECK(gateway->describe_peer() == firmware_address);
  REQUIRE(gateway->send(Message{0, 0, config_for("random_walk")}));
  auto c = receive(*firmware);
  REQUIRE(c);
  CHECK(c->type() == MessageType::kConfig);
  CHECK(firmware->rejected().at("wire_foreign_sender") == 1);
  CHECK_FALSE(gateway->rejected().count("wire_out_of_order"));
  // The firmware gone, the gateway takes the next hello from wherever it comes.
  gateway->release_peer();
  send_to("127.0.0.1:" + port, Message{0, 0, Hello{kAnyRobot, "", "", 0, 2, 0}});
  auto h = receive(*gateway);
  REQUIRE(h);
  CHECK(std::get<Hello>(h->body).firmware_session == 2);
  CHECK(gateway->describe_peer() != firmware_address);
  ::close(rogue);
}

TEST_CASE("a bad link URI is refused saying what is expected", "[link]") {
  CHECK_THROWS_WITH(open_link("tcp:host:1", LinkEnd::kGateway), Catch::Contains("unknown scheme"));
  CHECK_THROWS_WITH(open_link("pty:/tmp/x", LinkEnd::kFirmware), Catch::Contains("gateway's end"));
  CHECK_THROWS_WITH(open_link("serial:/nonexistent/tty", LinkEnd::kFirmware),
                    Catch::Contains("cannot open"));
  CHECK_THROWS_WITH(open_link("udp:127.0.0.1", LinkEnd::kFirmware), Catch::Contains("udp:HOST:PORT"));
}

TEST_CASE("the firmware refuses a configuration it cannot or must not run, saying why", "[firmware]") {
  firmware::Identity any;
  CHECK(firmware::config_problem(config_for("random_walk"), any).empty());
  CHECK_THAT(firmware::config_problem(config_for("no_such_controller"), any),
             Catch::Contains("not built into this firmware"));
  firmware::Identity epuck;
  epuck.robot_kind = "epuck";
  CHECK_THAT(firmware::config_problem(config_for("random_walk"), epuck),
             Catch::Contains("robot kind: the firmware is epuck, the run's robots are marxbot"));
  firmware::Identity robot5;
  robot5.robot_id = 5;
  CHECK_THAT(firmware::config_problem(config_for("random_walk"), robot5), Catch::Contains("robot id"));
  Config damaged = config_for("random_walk");
  damaged.params_json = R"({"x":1})";
  CHECK_THAT(firmware::config_problem(damaged, any), Catch::Contains("do not match their hash"));
  firmware::Identity hashed;
  hashed.params_hash = 1;
  CHECK_THAT(firmware::config_problem(config_for("random_walk"), hashed),
             Catch::Contains("parameters hash: the firmware expects 0000000000000001"));
}

TEST_CASE("the hardware backend names each device's field and refuses to start without the devices",
          "[firmware]") {
  for (RobotKind kind : {RobotKind::kMarxbot, RobotKind::kEpuck}) {
    const auto devices = firmware::hardware_devices(kind);
    REQUIRE_FALSE(devices.empty());
    std::string roles;
    for (const auto& d : devices) roles += d.role + "\n";
    for (const char* field : {"proximity", "ground", "left_mps", "odometry_left_m", "neighbours",
                              "messages", "broadcast", "blobs", "gripper"}) {
      INFO(to_string(kind) << ": " << field);
      CHECK(roles.find(field) != std::string::npos);
    }
    // This test machine has neither robot's buses: the backend refuses, listing them.
    bool present = false;
    for (const auto& d : devices) present = present || (!d.path.empty() && std::filesystem::exists(d.path));
    if (!present) {
      CHECK_THROWS_WITH(firmware::make_hardware_body(kind), Catch::Contains("missing"));
    } else {
      CHECK_THROWS_WITH(firmware::make_hardware_body(kind), Catch::Contains("not written yet"));
    }
  }
}
