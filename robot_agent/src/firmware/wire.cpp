// The firmware wire protocol: encoding, decoding and the stream decoder's resynchronisation
// (layout in docs/firmware.md). Integers and doubles are little-endian; doubles travel as
// their IEEE-754 bits, so a frame crosses the wire bit for bit.

#include "swarm/firmware/wire.h"

#include <boost/crc.hpp>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>

namespace swarm::wire {
namespace {

static_assert(std::numeric_limits<double>::is_iec559, "doubles travel as IEEE-754 bits");

class Writer {
 public:
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { le(v); }
  void u32(std::uint32_t v) { le(v); }
  void u64(std::uint64_t v) { le(v); }
  void i32(std::int32_t v) { le(static_cast<std::uint32_t>(v)); }
  void f64(double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    le(bits);
  }
  void flag(bool v) { u8(v ? 1 : 0); }
  // A count of at most `max` as u16 (u8 when max < 256).
  void count(std::size_t n, std::size_t max, const char* what) {
    if (n > max) {
      throw std::length_error(std::string("wire: ") + what + ": " + std::to_string(n) +
                              " is more than " + std::to_string(max));
    }
    if (max < 256) {
      u8(static_cast<std::uint8_t>(n));
    } else {
      u16(static_cast<std::uint16_t>(n));
    }
  }
  void str(const std::string& s, std::size_t max, const char* what) {
    count(s.size(), max, what);
    out_.insert(out_.end(), s.begin(), s.end());
  }
  void bytes(const std::vector<std::uint8_t>& b, std::size_t max, const char* what) {
    count(b.size(), max, what);
    out_.insert(out_.end(), b.begin(), b.end());
  }
  std::vector<std::uint8_t>& out() { return out_; }

 private:
  template <typename T>
  void le(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i) out_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  std::vector<std::uint8_t> out_;
};

// Reads a payload; any read past its end or out of range makes ok() false.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  bool ok() const { return ok_; }
  bool done() const { return ok_ && p_ == end_; }
  std::uint8_t u8() { return le<std::uint8_t>(); }
  std::uint16_t u16() { return le<std::uint16_t>(); }
  std::uint32_t u32() { return le<std::uint32_t>(); }
  std::uint64_t u64() { return le<std::uint64_t>(); }
  std::int32_t i32() { return static_cast<std::int32_t>(le<std::uint32_t>()); }
  double f64() {
    const std::uint64_t bits = le<std::uint64_t>();
    double v = 0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  bool flag() {
    const std::uint8_t v = u8();
    if (v > 1) ok_ = false;
    return v == 1;
  }
  std::uint8_t enumeration(std::uint8_t max) {
    const std::uint8_t v = u8();
    if (v > max) ok_ = false;
    return v;
  }
  std::size_t count(std::size_t max) {
    const std::size_t n = max < 256 ? u8() : u16();
    if (n > max) {
      ok_ = false;
      return 0;
    }
    // Each element takes at least one byte: a count beyond the payload is a lie.
    if (n > static_cast<std::size_t>(end_ - p_)) {
      ok_ = false;
      return 0;
    }
    return n;
  }
  std::string str(std::size_t max) {
    const std::size_t n = count(max);
    if (!ok_) return {};
    std::string s(reinterpret_cast<const char*>(p_), n);
    p_ += n;
    return s;
  }
  std::vector<std::uint8_t> bytes(std::size_t max) {
    const std::size_t n = count(max);
    if (!ok_) return {};
    std::vector<std::uint8_t> b(p_, p_ + n);
    p_ += n;
    return b;
  }

 private:
  template <typename T>
  T le() {
    if (!ok_ || static_cast<std::size_t>(end_ - p_) < sizeof(T)) {
      ok_ = false;
      return 0;
    }
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<std::uint64_t>(p_[i]) << (8 * i);
    p_ += sizeof(T);
    return static_cast<T>(v);
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  bool ok_ = true;
};

void put(Writer& w, const Hello& h) {
  w.u32(h.robot_id);
  w.str(h.robot_kind, kMaxKindChars, "hello robot kind");
  w.str(h.controller, kMaxControllerChars, "hello controller");
  w.u64(h.params_hash);
  w.u64(h.firmware_session);
  w.u64(h.link_nonce);
}
bool get(Reader& r, Hello& h) {
  h.robot_id = r.u32();
  h.robot_kind = r.str(kMaxKindChars);
  h.controller = r.str(kMaxControllerChars);
  h.params_hash = r.u64();
  h.firmware_session = r.u64();
  h.link_nonce = r.u64();
  return r.done();
}

void put(Writer& w, const RobotSpec& s) {
  w.u8(static_cast<std::uint8_t>(s.kind));
  w.f64(s.radius_m);
  w.f64(s.height_m);
  w.f64(s.wheel_base_m);
  w.f64(s.max_speed_mps);
  w.f64(s.mass_kg);
  w.u16(static_cast<std::uint16_t>(s.proximity_count));
  w.f64(s.proximity_range_m);
  w.f64(s.rab_range_m);
  w.f64(s.message_range_m);
  w.u16(static_cast<std::uint16_t>(s.payload_bytes));
  w.f64(s.camera_range_m);
  w.flag(s.has_gripper);
  w.f64(s.wheel_noise_sigma);
}
void get(Reader& r, RobotSpec& s) {
  s.kind = static_cast<RobotKind>(r.enumeration(static_cast<std::uint8_t>(RobotKind::kEpuck)));
  s.radius_m = r.f64();
  s.height_m = r.f64();
  s.wheel_base_m = r.f64();
  s.max_speed_mps = r.f64();
  s.mass_kg = r.f64();
  s.proximity_count = r.u16();
  s.proximity_range_m = r.f64();
  s.rab_range_m = r.f64();
  s.message_range_m = r.f64();
  s.payload_bytes = r.u16();
  s.camera_range_m = r.f64();
  s.has_gripper = r.flag();
  s.wheel_noise_sigma = r.f64();
}

void put(Writer& w, const Config& c) {
  if (c.spec.proximity_count < 0 || c.spec.proximity_count > 0xFFFF || c.spec.payload_bytes < 0 ||
      c.spec.payload_bytes > 0xFFFF) {
    throw std::length_error("wire: config robot spec counts out of range");
  }
  w.u64(c.firmware_session);
  w.u32(c.robot_id);
  w.str(c.controller, kMaxControllerChars, "config controller");
  w.str(c.params_json, kMaxParamsChars, "config parameters");
  w.u64(c.params_hash);
  w.u64(c.run_seed);
  w.f64(c.dt_s);
  w.flag(c.realtime);
  w.f64(c.clock_speed);
  put(w, c.spec);
  w.f64(c.true_nest.x());
  w.f64(c.true_nest.y());
  w.count(c.true_sources.size(), kMaxSources, "config sources");
  for (const Vec2& s : c.true_sources) {
    w.f64(s.x());
    w.f64(s.y());
  }
}
bool get(Reader& r, Config& c) {
  c.firmware_session = r.u64();
  c.robot_id = r.u32();
  c.controller = r.str(kMaxControllerChars);
  c.params_json = r.str(kMaxParamsChars);
  c.params_hash = r.u64();
  c.run_seed = r.u64();
  c.dt_s = r.f64();
  c.realtime = r.flag();
  c.clock_speed = r.f64();
  get(r, c.spec);
  const double nx = r.f64(), ny = r.f64();
  c.true_nest = Vec2(nx, ny);
  const std::size_t n = r.count(kMaxSources);
  c.true_sources.clear();
  for (std::size_t i = 0; i < n && r.ok(); ++i) {
    const double x = r.f64(), y = r.f64();
    c.true_sources.emplace_back(x, y);
  }
  return r.done();
}

void put(Writer& w, const Ready& m) {
  w.u64(m.firmware_session);
  w.u64(m.params_hash);
}
bool get(Reader& r, Ready& m) {
  m.firmware_session = r.u64();
  m.params_hash = r.u64();
  return r.done();
}

void put(Writer& w, const SensorFrame& f) {
  w.u32(f.robot_id);
  w.u8(static_cast<std::uint8_t>(f.ground));
  w.count(f.proximity.size(), kMaxProximity, "frame proximity readings");
  for (const auto& p : f.proximity) {
    w.f64(p.angle_rad);
    w.flag(p.detected);
    w.f64(p.distance_m);
  }
  w.count(f.neighbours.size(), kMaxNeighbours, "frame neighbours");
  for (const auto& n : f.neighbours) {
    w.u32(n.id);
    w.f64(n.range_m);
    w.f64(n.bearing_rad);
  }
  w.count(f.messages.size(), kMaxMessages, "frame messages");
  for (const auto& m : f.messages) {
    w.u32(m.sender);
    w.f64(m.range_m);
    w.f64(m.bearing_rad);
    w.bytes(m.payload, kMaxPayload, "frame message payload");
  }
  w.count(f.blobs.size(), kMaxBlobs, "frame camera blobs");
  for (const auto& b : f.blobs) {
    w.f64(b.range_m);
    w.f64(b.bearing_rad);
  }
  w.flag(f.gripper_holding);
  w.f64(f.odometry_left_m);
  w.f64(f.odometry_right_m);
  w.flag(f.has_true_pose);
  w.f64(f.true_pose.x_m);
  w.f64(f.true_pose.y_m);
  w.f64(f.true_pose.theta_rad);
}
bool get(Reader& r, SensorFrame& f) {
  f.robot_id = r.u32();
  f.ground = static_cast<GroundColour>(r.enumeration(static_cast<std::uint8_t>(GroundColour::kBlack)));
  f.proximity.resize(r.count(kMaxProximity));
  for (auto& p : f.proximity) {
    p.angle_rad = r.f64();
    p.detected = r.flag();
    p.distance_m = r.f64();
  }
  f.neighbours.resize(r.count(kMaxNeighbours));
  for (auto& n : f.neighbours) {
    n.id = r.u32();
    n.range_m = r.f64();
    n.bearing_rad = r.f64();
  }
  f.messages.resize(r.count(kMaxMessages));
  for (auto& m : f.messages) {
    m.sender = r.u32();
    m.range_m = r.f64();
    m.bearing_rad = r.f64();
    m.payload = r.bytes(kMaxPayload);
  }
  f.blobs.resize(r.count(kMaxBlobs));
  for (auto& b : f.blobs) {
    b.range_m = r.f64();
    b.bearing_rad = r.f64();
  }
  f.gripper_holding = r.flag();
  f.odometry_left_m = r.f64();
  f.odometry_right_m = r.f64();
  f.has_true_pose = r.flag();
  f.true_pose.x_m = r.f64();
  f.true_pose.y_m = r.f64();
  f.true_pose.theta_rad = r.f64();
  return r.done();
}

void put(Writer& w, const Command& m) {
  const ActuatorCommand& c = m.command;
  w.u32(c.robot_id);
  w.f64(c.left_mps);
  w.f64(c.right_mps);
  w.u8(static_cast<std::uint8_t>(c.gripper));
  w.flag(c.broadcast);
  w.bytes(c.message, kMaxPayload, "command message");
  const Telemetry& t = m.telemetry;
  w.u16(t.state);
  w.flag(t.has_odometry);
  w.f64(t.odometry_pose.x_m);
  w.f64(t.odometry_pose.y_m);
  w.f64(t.odometry_pose.theta_rad);
  w.count(t.numbers.size(), kMaxTelemetryNumbers, "telemetry numbers");
  for (double v : t.numbers) w.f64(v);
  w.count(t.lists.size(), kMaxTelemetryLists, "telemetry lists");
  for (const auto& list : t.lists) {
    w.count(list.size(), kMaxTelemetryListLength, "telemetry list");
    for (std::int32_t v : list) w.i32(v);
  }
}
bool get(Reader& r, Command& m) {
  ActuatorCommand& c = m.command;
  c.robot_id = r.u32();
  c.left_mps = r.f64();
  c.right_mps = r.f64();
  c.gripper = static_cast<GripperAction>(r.enumeration(static_cast<std::uint8_t>(GripperAction::kDrop)));
  c.broadcast = r.flag();
  c.message = r.bytes(kMaxPayload);
  Telemetry& t = m.telemetry;
  t.state = r.u16();
  t.has_odometry = r.flag();
  t.odometry_pose.x_m = r.f64();
  t.odometry_pose.y_m = r.f64();
  t.odometry_pose.theta_rad = r.f64();
  t.numbers.resize(r.count(kMaxTelemetryNumbers));
  for (double& v : t.numbers) v = r.f64();
  t.lists.resize(r.count(kMaxTelemetryLists));
  for (auto& list : t.lists) {
    list.resize(r.count(kMaxTelemetryListLength));
    for (std::int32_t& v : list) v = r.i32();
  }
  return r.done();
}

void put(Writer& w, const Bye& b) {
  w.u8(static_cast<std::uint8_t>(b.code));
  w.str(b.reason.substr(0, kMaxReasonChars), kMaxReasonChars, "bye reason");
}
bool get(Reader& r, Bye& b) {
  b.code = static_cast<ByeReason>(r.enumeration(static_cast<std::uint8_t>(ByeReason::kShutdown)));
  b.reason = r.str(kMaxReasonChars);
  return r.done();
}

std::uint32_t read_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
std::uint64_t read_u64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(read_u32(p)) | static_cast<std::uint64_t>(read_u32(p + 4)) << 32;
}

template <typename T>
std::optional<Message> body_of(std::uint64_t sequence, std::uint64_t tick, const std::uint8_t* p,
                               std::size_t n) {
  Reader r(p, n);
  T body;
  if (!get(r, body)) return std::nullopt;
  if constexpr (std::is_same_v<T, SensorFrame>) body.tick = tick;
  if constexpr (std::is_same_v<T, Command>) body.command.tick = tick;
  Message m;
  m.sequence = sequence;
  m.tick = tick;
  m.body = std::move(body);
  return m;
}

enum class Parse { kOk, kBadPayload, kUnknownType };

// The body of a checked message (header at p, payload after it).
Parse parse(const std::uint8_t* p, Message& out) {
  const auto type = p[3];
  const std::size_t n = read_u32(p + 4);
  const std::uint64_t sequence = read_u64(p + 8), tick = read_u64(p + 16);
  const std::uint8_t* payload = p + kHeaderBytes;
  std::optional<Message> m;
  switch (static_cast<MessageType>(type)) {
    case MessageType::kHello: m = body_of<Hello>(sequence, tick, payload, n); break;
    case MessageType::kConfig: m = body_of<Config>(sequence, tick, payload, n); break;
    case MessageType::kReady: m = body_of<Ready>(sequence, tick, payload, n); break;
    case MessageType::kFrame: m = body_of<SensorFrame>(sequence, tick, payload, n); break;
    case MessageType::kCommand: m = body_of<Command>(sequence, tick, payload, n); break;
    case MessageType::kBye: m = body_of<Bye>(sequence, tick, payload, n); break;
    default: return Parse::kUnknownType;
  }
  if (!m) return Parse::kBadPayload;
  out = std::move(*m);
  return Parse::kOk;
}

// A hello or a config opens a link session: the sender's sequence starts over.
bool opens_session(const Message& m) {
  return m.type() == MessageType::kHello || m.type() == MessageType::kConfig;
}

bool in_order(const Message& m, std::optional<std::uint64_t>& last) {
  if (!opens_session(m) && last && m.sequence <= *last) return false;
  last = m.sequence;
  return true;
}

bool is_mark(const std::uint8_t* p) { return p[0] == kMagic0 && p[1] == kMagic1 && p[2] == kVersion; }

bool crc_ok(const std::uint8_t* p, std::size_t payload) {
  return crc32(p, kHeaderBytes + payload) == read_u32(p + kHeaderBytes + payload);
}

}  // namespace

MessageType Message::type() const {
  return static_cast<MessageType>(body.index() + 1);  // the variant lists the types in order
}

const char* to_string(Rejection reason) {
  switch (reason) {
    case Rejection::kGarbage: return "wire_garbage";
    case Rejection::kWrongVersion: return "wire_wrong_version";
    case Rejection::kOversized: return "wire_oversized";
    case Rejection::kTruncated: return "wire_truncated";
    case Rejection::kBadCrc: return "wire_bad_crc";
    case Rejection::kOutOfOrder: return "wire_out_of_order";
    case Rejection::kBadPayload: return "wire_bad_payload";
    case Rejection::kUnknownType: return "wire_unknown_type";
  }
  return "wire_unknown";
}

std::uint64_t params_hash(const nlohmann::json& params) {
  const std::string text = params.dump();
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  boost::crc_32_type crc;
  crc.process_bytes(data, size);
  return crc.checksum();
}

std::vector<std::uint8_t> encode(const Message& message) {
  Writer w;
  for (std::size_t i = 0; i < kHeaderBytes; ++i) w.u8(0);
  std::visit([&](const auto& body) { put(w, body); }, message.body);
  std::vector<std::uint8_t>& out = w.out();
  const std::size_t payload = out.size() - kHeaderBytes;
  if (payload > kMaxPayloadBytes) {
    throw std::length_error("wire: payload of " + std::to_string(payload) + " bytes is more than " +
                            std::to_string(kMaxPayloadBytes));
  }
  Writer h;
  h.u8(kMagic0);
  h.u8(kMagic1);
  h.u8(kVersion);
  h.u8(static_cast<std::uint8_t>(message.type()));
  h.u32(static_cast<std::uint32_t>(payload));
  h.u64(message.sequence);
  h.u64(message.tick);
  std::memcpy(out.data(), h.out().data(), kHeaderBytes);
  const std::uint32_t crc = crc32(out.data(), out.size());
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  return out;
}

void StreamDecoder::feed(const std::uint8_t* data, std::size_t size) {
  if (start_ > 0 && start_ * 2 > buffer_.size()) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
  buffer_.insert(buffer_.end(), data, data + size);
}

void StreamDecoder::reject(Rejection reason) {
  ++rejected_[to_string(reason)];
  resyncing_ = true;
}

void StreamDecoder::drop(std::size_t bytes) { start_ += bytes; }

void StreamDecoder::reset() {
  if (pending_bytes() > 0) {
    // Bytes of a message that never finished (or garbage): the stream ended inside it.
    const std::uint8_t* p = buffer_.data() + start_;
    if (pending_bytes() >= 2 && p[0] == kMagic0 && p[1] == kMagic1) {
      reject(Rejection::kTruncated);
    } else {
      reject(Rejection::kGarbage);
    }
  }
  buffer_.clear();
  start_ = 0;
  resyncing_ = false;
  last_sequence_.reset();
}

std::optional<Message> StreamDecoder::next() {
  for (;;) {
    const std::uint8_t* p = buffer_.data() + start_;
    const std::size_t have = pending_bytes();
    // 1. A message mark at the start; skip (and count once) what is not one.
    std::size_t skip = 0;
    while (skip < have && !(p[skip] == kMagic0 && (skip + 1 == have || p[skip + 1] == kMagic1))) ++skip;
    if (skip > 0) {
      if (!resyncing_) reject(Rejection::kGarbage);
      drop(skip);
      continue;
    }
    if (have < kHeaderBytes) return std::nullopt;
    // 2. The header: version, then the declared length.
    const std::size_t length = read_u32(p + 4);
    if (p[2] != kVersion) {
      reject(Rejection::kWrongVersion);
      // Skip the whole message when its length is plausible (its CRC is of no known layout).
      if (length <= kMaxPayloadBytes && have >= kHeaderBytes + length + kCrcBytes) {
        drop(kHeaderBytes + length + kCrcBytes);
      } else {
        drop(2);
      }
      continue;
    }
    if (length > kMaxPayloadBytes) {
      reject(Rejection::kOversized);
      drop(2);
      continue;
    }
    const std::size_t total = kHeaderBytes + length + kCrcBytes;
    // 3. Another message beginning inside this one, whole and checked: this one was cut short.
    auto inner_message = [&](std::size_t upto) -> std::size_t {
      for (std::size_t q = 2; q + kHeaderBytes <= upto; ++q) {
        if (!is_mark(p + q)) continue;
        const std::size_t n = read_u32(p + q + 4);
        if (n <= kMaxPayloadBytes && q + kHeaderBytes + n + kCrcBytes <= have && crc_ok(p + q, n)) {
          return q;
        }
      }
      return 0;
    };
    if (have < total) {
      if (const std::size_t q = inner_message(have)) {
        reject(Rejection::kTruncated);
        drop(q);
        continue;
      }
      return std::nullopt;
    }
    // 4. The checksum.
    if (!crc_ok(p, length)) {
      if (const std::size_t q = inner_message(total)) {
        reject(Rejection::kTruncated);
        drop(q);
      } else {
        reject(Rejection::kBadCrc);
        drop(total);
      }
      continue;
    }
    // 5. The body and the order.
    Message m;
    const Parse parsed = parse(p, m);
    drop(total);
    if (parsed != Parse::kOk) {
      reject(parsed == Parse::kUnknownType ? Rejection::kUnknownType : Rejection::kBadPayload);
      continue;
    }
    resyncing_ = false;
    if (!in_order(m, last_sequence_)) {
      ++rejected_[to_string(Rejection::kOutOfOrder)];
      continue;
    }
    return m;
  }
}

std::optional<Message> decode_datagram(const std::uint8_t* data, std::size_t size,
                                       std::optional<std::uint64_t>& last_sequence,
                                       RejectionCounts& rejected) {
  auto reject = [&](Rejection r) -> std::optional<Message> {
    ++rejected[to_string(r)];
    return std::nullopt;
  };
  if (size < 2 || data[0] != kMagic0 || data[1] != kMagic1) return reject(Rejection::kGarbage);
  if (size < kHeaderBytes) return reject(Rejection::kTruncated);
  if (data[2] != kVersion) return reject(Rejection::kWrongVersion);
  const std::size_t length = read_u32(data + 4);
  if (length > kMaxPayloadBytes) return reject(Rejection::kOversized);
  if (size < kHeaderBytes + length + kCrcBytes) return reject(Rejection::kTruncated);
  if (size > kHeaderBytes + length + kCrcBytes) return reject(Rejection::kGarbage);
  if (!crc_ok(data, length)) return reject(Rejection::kBadCrc);
  Message m;
  const Parse parsed = parse(data, m);
  if (parsed != Parse::kOk) {
    return reject(parsed == Parse::kUnknownType ? Rejection::kUnknownType : Rejection::kBadPayload);
  }
  if (!in_order(m, last_sequence)) return reject(Rejection::kOutOfOrder);
  return m;
}

}  // namespace swarm::wire
