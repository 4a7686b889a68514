// The firmware wire protocol: every message survives a round trip bit for bit; every kind of
// bad input is dropped and counted by its reason, and the stream finds the next good message.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>

#include "swarm/firmware/wire.h"

using namespace swarm;
using namespace swarm::wire;

namespace {

SensorFrame busy_frame() {
  SensorFrame f;
  f.robot_id = 3;
  f.tick = 1234567;
  f.ground = GroundColour::kGrey;
  for (int i = 0; i < 24; ++i) f.proximity.push_back({0.2617993877991494 * i, i % 3 == 0, 0.001 * i});
  f.neighbours = {{1, 0.5, -3.0}, {7, 0.999, 3.14159}};
  f.messages = {{1, 0.5, -3.0, {1, 2, 3, 255}}, {7, 0.25, 0.1, std::vector<std::uint8_t>(64, 0xA5)}};
  f.blobs = {{0.3, 1.0 / 3.0}};
  f.gripper_holding = true;
  f.odometry_left_m = 0.1 / 3.0;
  f.odometry_right_m = -std::numeric_limits<double>::denorm_min();
  f.has_true_pose = true;
  f.true_pose = {1.5, -2.25, 0.7};
  return f;
}

Command busy_command() {
  Command c;
  c.command.robot_id = 3;
  c.command.tick = 99;
  c.command.left_mps = 0.123456789;
  c.command.right_mps = -0.3;
  c.command.gripper = GripperAction::kDrop;
  c.command.broadcast = true;
  c.command.message = {0, 1, 0xA5, 0x5A, 1};
  c.telemetry.state = 5;
  c.telemetry.has_odometry = true;
  c.telemetry.odometry_pose = {0.1, 0.2, -0.3};
  c.telemetry.numbers = {1.0, std::nan(""), 1e300};
  c.telemetry.lists = {{1, -2, 3}, {}};
  return c;
}

Config busy_config() {
  Config c;
  c.firmware_session = 0xDEADBEEFCAFEull;
  c.robot_id = 3;
  c.controller = "random_walk";
  c.params_json = R"({"a":1,"b":[1,2]})";
  c.params_hash = params_hash(nlohmann::json::parse(c.params_json));
  c.run_seed = 42;
  c.dt_s = 0.1;
  c.realtime = true;
  c.clock_speed = 2.0;
  c.spec = default_robot_spec(RobotKind::kEpuck);
  c.true_nest = Vec2(-1.0, 0.5);
  c.true_sources = {Vec2(1, 1), Vec2(2, -2)};
  return c;
}

Message message(std::uint64_t sequence, decltype(Message::body) body, std::uint64_t tick = 0) {
  Message m;
  m.sequence = sequence;
  m.tick = tick;
  m.body = std::move(body);
  return m;
}

// Bit-level equality of doubles (NaN included).
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

Message round_trip(const Message& m) {
  const auto bytes = encode(m);
  StreamDecoder d;
  d.feed(bytes.data(), bytes.size());
  auto out = d.next();
  REQUIRE(out);
  REQUIRE(d.rejected().empty());
  REQUIRE(d.pending_bytes() == 0);
  REQUIRE(out->sequence == m.sequence);
  REQUIRE(out->tick == m.tick);
  REQUIRE(out->type() == m.type());
  return *out;
}

std::vector<std::uint8_t> concat(std::initializer_list<std::vector<std::uint8_t>> parts) {
  std::vector<std::uint8_t> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// Feeds `bytes` in one go; the valid messages, in order.
std::vector<Message> decode_all(StreamDecoder& d, const std::vector<std::uint8_t>& bytes) {
  d.feed(bytes.data(), bytes.size());
  std::vector<Message> out;
  while (auto m = d.next()) out.push_back(std::move(*m));
  return out;
}

Message ready(std::uint64_t sequence) { return message(sequence, Ready{7, 8}); }

}  // namespace

TEST_CASE("a sensor frame crosses the wire bit for bit", "[wire]") {
  const SensorFrame f = busy_frame();
  const Message out = round_trip(message(17, f, f.tick));
  const auto& g = std::get<SensorFrame>(out.body);
  CHECK(g.robot_id == f.robot_id);
  CHECK(g.tick == f.tick);
  CHECK(g.ground == f.ground);
  REQUIRE(g.proximity.size() == f.proximity.size());
  for (std::size_t i = 0; i < f.proximity.size(); ++i) {
    CHECK(same(g.proximity[i].angle_rad, f.proximity[i].angle_rad));
    CHECK(g.proximity[i].detected == f.proximity[i].detected);
    CHECK(same(g.proximity[i].distance_m, f.proximity[i].distance_m));
  }
  REQUIRE(g.neighbours.size() == 2);
  CHECK(g.neighbours[1].id == 7);
  CHECK(same(g.neighbours[1].bearing_rad, 3.14159));
  REQUIRE(g.messages.size() == 2);
  CHECK(g.messages[0].payload == f.messages[0].payload);
  CHECK(g.messages[1].payload == f.messages[1].payload);
  CHECK(same(g.messages[1].range_m, 0.25));
  REQUIRE(g.blobs.size() == 1);
  CHECK(same(g.blobs[0].bearing_rad, 1.0 / 3.0));
  CHECK(g.gripper_holding);
  CHECK(same(g.odometry_left_m, f.odometry_left_m));
  CHECK(same(g.odometry_right_m, f.odometry_right_m));
  CHECK(g.has_true_pose);
  CHECK(same(g.true_pose.theta_rad, 0.7));
}

TEST_CASE("a command with telemetry crosses the wire bit for bit", "[wire]") {
  const Command c = busy_command();
  const Message out = round_trip(message(3, c, c.command.tick));
  const auto& g = std::get<Command>(out.body);
  CHECK(g.command.robot_id == 3);
  CHECK(g.command.tick == 99);
  CHECK(same(g.command.left_mps, c.command.left_mps));
  CHECK(same(g.command.right_mps, c.command.right_mps));
  CHECK(g.command.gripper == GripperAction::kDrop);
  CHECK(g.command.broadcast);
  CHECK(g.command.message == c.command.message);
  CHECK(g.telemetry.state == 5);
  CHECK(g.telemetry.has_odometry);
  CHECK(same(g.telemetry.odometry_pose.theta_rad, -0.3));
  REQUIRE(g.telemetry.numbers.size() == 3);
  for (int i = 0; i < 3; ++i) CHECK(same(g.telemetry.numbers[i], c.telemetry.numbers[i]));
  CHECK(g.telemetry.lists == c.telemetry.lists);
}

TEST_CASE("hello, config, ready and bye cross the wire unchanged", "[wire]") {
  Hello h{3, "marxbot", "random_walk", 0x0123456789ABCDEFull, 77, 0xFEDCBA9876543210ull};
  const auto hello = std::get<Hello>(round_trip(message(0, h)).body);
  CHECK(hello.robot_id == 3);
  CHECK(hello.robot_kind == "marxbot");
  CHECK(hello.controller == "random_walk");
  CHECK(hello.params_hash == h.params_hash);
  CHECK(hello.firmware_session == 77);
  CHECK(hello.link_nonce == h.link_nonce);

  const Config c = busy_config();
  const auto config = std::get<Config>(round_trip(message(1, c)).body);
  CHECK(config.firmware_session == c.firmware_session);
  CHECK(config.robot_id == 3);
  CHECK(config.controller == c.controller);
  CHECK(config.params_json == c.params_json);
  CHECK(config.params_hash == c.params_hash);
  CHECK(config.run_seed == 42);
  CHECK(config.realtime);
  CHECK(config.clock_speed == 2.0);
  CHECK(config.spec.kind == RobotKind::kEpuck);
  CHECK(config.spec.proximity_count == c.spec.proximity_count);
  CHECK(same(config.spec.wheel_base_m, c.spec.wheel_base_m));
  CHECK(config.spec.payload_bytes == c.spec.payload_bytes);
  CHECK(config.spec.has_gripper == c.spec.has_gripper);
  CHECK(config.true_nest == c.true_nest);
  CHECK(config.true_sources == c.true_sources);

  const auto r = std::get<Ready>(round_trip(message(2, Ready{5, 6})).body);
  CHECK(r.firmware_session == 5);
  CHECK(r.params_hash == 6);

  const auto b = std::get<Bye>(round_trip(message(3, Bye{ByeReason::kRefused, "robot kind epuck"})).body);
  CHECK(b.code == ByeReason::kRefused);
  CHECK(b.reason == "robot kind epuck");
}

TEST_CASE("the parameters hash is that of the canonical JSON text", "[wire]") {
  CHECK(params_hash(nlohmann::json::parse(R"({"b":1,"a":2})")) ==
        params_hash(nlohmann::json::parse(R"({ "a": 2, "b": 1 })")));
  CHECK(params_hash(nlohmann::json::parse(R"({"a":2})")) != params_hash(nlohmann::json::parse(R"({"a":3})")));
  // CRC-32 check value of the IEEE polynomial (as zlib's crc32("123456789")).
  const char* check = "123456789";
  CHECK(crc32(reinterpret_cast<const std::uint8_t*>(check), 9) == 0xCBF43926u);
}

TEST_CASE("a message past its bounds is not encoded", "[wire]") {
  SensorFrame f;
  f.proximity.resize(kMaxProximity + 1);
  CHECK_THROWS_AS(encode(message(0, f)), std::length_error);
  Command c;
  c.command.message.resize(kMaxPayload + 1);
  CHECK_THROWS_AS(encode(message(0, c)), std::length_error);
  // A frame at every bound fits in one message.
  SensorFrame full;
  full.proximity.resize(kMaxProximity);
  full.neighbours.resize(kMaxNeighbours);
  full.messages.resize(kMaxMessages);
  for (auto& m : full.messages) m.payload.resize(kMaxPayload);
  full.blobs.resize(kMaxBlobs);
  CHECK(encode(message(0, full)).size() <= kMaxMessageBytes);
}

TEST_CASE("each kind of bad input is dropped, counted by reason, and the next message taken",
          "[wire][faults]") {
  const auto good1 = encode(ready(1));
  const auto good2 = encode(ready(2));
  StreamDecoder d;
  std::vector<std::uint8_t> bad;
  std::string reason;

  SECTION("bad CRC") {
    bad = encode(ready(5));
    bad[kHeaderBytes + 3] ^= 0x10;
    reason = "wire_bad_crc";
  }
  SECTION("truncated: another message begins inside it") {
    bad = encode(message(5, busy_frame(), 7));
    bad.resize(bad.size() / 2);
    reason = "wire_truncated";
  }
  SECTION("oversized: a declared length past the bound") {
    bad = encode(ready(5));
    const std::uint32_t huge = kMaxPayloadBytes + 1;
    std::memcpy(bad.data() + 4, &huge, 4);
    reason = "wire_oversized";
  }
  SECTION("wrong version") {
    bad = encode(ready(5));
    bad[2] = kVersion + 1;
    reason = "wire_wrong_version";
  }
  SECTION("garbage between messages") {
    bad = {0x00, 0xFF, 0x13, 0xA5, 0x37};
    reason = "wire_garbage";
  }
  SECTION("a valid checksum over a body that is not a message") {
    Message m = ready(5);
    bad = encode(m);
    // Claim a hello (a different body layout) and fix the CRC up.
    bad[3] = static_cast<std::uint8_t>(MessageType::kHello);
    const std::uint32_t crc = crc32(bad.data(), bad.size() - kCrcBytes);
    std::memcpy(bad.data() + bad.size() - kCrcBytes, &crc, 4);
    reason = "wire_bad_payload";
  }
  SECTION("an unknown message type") {
    bad = encode(ready(5));
    bad[3] = 99;
    const std::uint32_t crc = crc32(bad.data(), bad.size() - kCrcBytes);
    std::memcpy(bad.data() + bad.size() - kCrcBytes, &crc, 4);
    reason = "wire_unknown_type";
  }
  const auto out = decode_all(d, concat({good1, bad, good2}));
  INFO(reason);
  REQUIRE(out.size() == 2);
  CHECK(out[0].sequence == 1);
  CHECK(out[1].sequence == 2);
  REQUIRE(d.rejected().size() == 1);
  CHECK(d.rejected().at(reason) == 1);
  CHECK(d.pending_bytes() == 0);
}

TEST_CASE("a message out of order is dropped and counted, and a hello starts the sequence over",
          "[wire][faults]") {
  StreamDecoder d;
  const auto out = decode_all(d, concat({encode(ready(4)), encode(ready(4)), encode(ready(3)),
                                         encode(ready(5)),
                                         encode(message(0, Hello{})),  // a restarted firmware
                                         encode(ready(1))}));
  REQUIRE(out.size() == 4);
  CHECK(out[1].sequence == 5);
  CHECK(out[2].type() == MessageType::kHello);
  CHECK(out[3].sequence == 1);
  CHECK(d.rejected().at("wire_out_of_order") == 2);
}

TEST_CASE("a message arriving a byte at a time is taken once whole", "[wire]") {
  StreamDecoder d;
  const auto bytes = encode(message(9, busy_frame(), 3));
  int taken = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    d.feed(&bytes[i], 1);
    if (d.next()) {
      ++taken;
      CHECK(i + 1 == bytes.size());
    }
  }
  CHECK(taken == 1);
  CHECK(d.rejected().empty());
}

TEST_CASE("a stream that ends inside a message counts it truncated", "[wire][faults]") {
  StreamDecoder d;
  auto bytes = encode(message(9, busy_frame(), 3));
  bytes.resize(40);
  d.feed(bytes.data(), bytes.size());
  CHECK_FALSE(d.next());
  d.reset();
  CHECK(d.rejected().at("wire_truncated") == 1);
  // The sequence starts over after a reset.
  const auto again = encode(ready(0));
  d.feed(again.data(), again.size());
  CHECK(d.next());
}

TEST_CASE("random bytes never crash the decoder and never yield a message", "[wire][faults]") {
  std::uint64_t state = 12345;
  StreamDecoder d;
  std::vector<std::uint8_t> noise(200000);
  for (auto& b : noise) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    b = static_cast<std::uint8_t>(state >> 56);
    if ((state >> 20) % 50 == 0) b = kMagic0;  // marks now and then
  }
  int taken = 0;
  for (std::size_t i = 0; i < noise.size(); i += 997) {
    d.feed(noise.data() + i, std::min<std::size_t>(997, noise.size() - i));
    while (d.next()) ++taken;
  }
  CHECK(taken == 0);
  CHECK_FALSE(d.rejected().empty());
  CHECK(d.pending_bytes() < kMaxMessageBytes);
}

TEST_CASE("a datagram is exactly one message, anything else is counted", "[wire][faults]") {
  RejectionCounts rejected;
  std::optional<std::uint64_t> last;
  auto bytes = encode(ready(1));
  CHECK(decode_datagram(bytes.data(), bytes.size(), last, rejected));
  CHECK_FALSE(decode_datagram(bytes.data(), bytes.size(), last, rejected));  // replayed
  CHECK(rejected.at("wire_out_of_order") == 1);
  auto two = encode(ready(2));
  CHECK_FALSE(decode_datagram(two.data(), two.size() - 1, last, rejected));
  CHECK(rejected.at("wire_truncated") == 1);
  two[10] ^= 1;
  CHECK_FALSE(decode_datagram(two.data(), two.size(), last, rejected));
  CHECK(rejected.at("wire_bad_crc") == 1);
}
