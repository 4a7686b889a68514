// The wire protocol's payloads byte by byte as docs/firmware.md writes them: each payload is
// built here by hand, in the documented order and types, and compared with what encode() makes
// from the field lists. A field moved, retyped or added in a list fails here, until the
// protocol version and docs/firmware.md say so.

#include <catch2/catch.hpp>
#include <cstring>

#include "swarm/firmware/wire.h"

using namespace swarm;
using namespace swarm::wire;

namespace {

// A payload in the documented types.
struct Bytes {
  std::vector<std::uint8_t> b;
  Bytes& le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    return *this;
  }
  Bytes& u8(std::uint64_t v) { return le(v, 1); }
  Bytes& u16(std::uint64_t v) { return le(v, 2); }
  Bytes& u32(std::uint64_t v) { return le(v, 4); }
  Bytes& u64(std::uint64_t v) { return le(v, 8); }
  Bytes& i32(std::int32_t v) { return le(static_cast<std::uint32_t>(v), 4); }
  Bytes& f64(double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, 8);
    return le(bits, 8);
  }
  Bytes& text(const std::string& s) {
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& str8(const std::string& s) { return u8(s.size()).text(s); }
  Bytes& str16(const std::string& s) { return u16(s.size()).text(s); }
};

// The payload encode() makes of `body` (header and CRC cut off).
std::vector<std::uint8_t> payload(decltype(Message::body) body, std::uint64_t tick = 0) {
  Message m;
  m.sequence = 1;
  m.tick = tick;
  m.body = std::move(body);
  const std::vector<std::uint8_t> bytes = encode(m);
  return {bytes.begin() + kHeaderBytes, bytes.end() - kCrcBytes};
}

}  // namespace

TEST_CASE("a frame's payload is laid out as docs/firmware.md says, its tick in the header",
          "[wire][layout]") {
  const SensorFrame f{7, 99, GroundColour::kGrey,
                      {{0.5, true, 0.25}},       // proximity
                      {{3, 1.5, -0.5}},          // neighbours
                      {{4, 0.75, 0.125, {9, 8}}},  // messages
                      {{2.5, -1.25}},            // blobs
                      true, 0.01, 0.02, true, {1.0, 2.0, 3.0}};
  Bytes e;
  e.u32(7).u8(1);
  e.u8(1).f64(0.5).u8(1).f64(0.25);
  e.u16(1).u32(3).f64(1.5).f64(-0.5);
  e.u16(1).u32(4).f64(0.75).f64(0.125).u8(2).u8(9).u8(8);
  e.u16(1).f64(2.5).f64(-1.25);
  e.u8(1).f64(0.01).f64(0.02).u8(1).f64(1.0).f64(2.0).f64(3.0);
  CHECK(payload(f, f.tick) == e.b);
}

TEST_CASE("a command's payload is laid out as docs/firmware.md says", "[wire][layout]") {
  const Command c{{5, 99, 0.1, -0.2, GripperAction::kGrab, true, {1, 2, 3}},
                  {300, true, {0.5, 0.25, -1.0}, {4.5}, {{-1, 2}, {}}}};
  Bytes e;
  e.u32(5).f64(0.1).f64(-0.2).u8(1).u8(1).u8(3).u8(1).u8(2).u8(3);
  e.u16(300).u8(1).f64(0.5).f64(0.25).f64(-1.0);
  e.u8(1).f64(4.5);
  e.u8(2).u8(2).i32(-1).i32(2).u8(0);
  CHECK(payload(c, 99) == e.b);
}

TEST_CASE("hello, config, ready and bye payloads are laid out as docs/firmware.md says",
          "[wire][layout]") {
  CHECK(payload(Hello{3, "epuck", "rw", 0x1122334455667788ull, 9, 10}) ==
        Bytes().u32(3).str8("epuck").str8("rw").u64(0x1122334455667788ull).u64(9).u64(10).b);

  const Config c{1, 2, "rw", "{}", 3, 4, 0.1, true, 2.0, default_robot_spec(RobotKind::kEpuck),
                 Vec2(-1.0, 0.5), {Vec2(1.0, 2.0)}};
  const RobotSpec& s = c.spec;
  Bytes e;
  e.u64(1).u32(2).str8("rw").str16("{}").u64(3).u64(4).f64(0.1).u8(1).f64(2.0);
  e.u8(1).f64(s.radius_m).f64(s.height_m).f64(s.wheel_base_m).f64(s.max_speed_mps).f64(s.mass_kg);
  e.u16(static_cast<std::uint64_t>(s.proximity_count)).f64(s.proximity_range_m).f64(s.rab_range_m);
  e.f64(s.message_range_m).u16(static_cast<std::uint64_t>(s.payload_bytes)).f64(s.camera_range_m);
  e.u8(s.has_gripper ? 1 : 0).f64(s.wheel_noise_sigma);
  e.f64(-1.0).f64(0.5).u8(1).f64(1.0).f64(2.0);
  CHECK(payload(c) == e.b);

  CHECK(payload(Ready{5, 6}) == Bytes().u64(5).u64(6).b);
  CHECK(payload(Bye{ByeReason::kRefused, "no"}) == Bytes().u8(1).str16("no").b);
  // A reason past its bound is cut to it, not refused.
  CHECK(payload(Bye{ByeReason::kShutdown, std::string(300, 'r')}) ==
        Bytes().u8(2).str16(std::string(kMaxReasonChars, 'r')).b);
}
