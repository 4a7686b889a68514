// The firmware wire protocol: encoding, decoding and the stream decoder's resynchronisation
// (layout in docs/firmware.md). Integers and doubles are little-endian; doubles travel as
// their IEEE-754 bits, so a frame crosses the wire bit for bit.

#include "swarm/firmware/wire.h"

#include <boost/crc.hpp>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string_view>
#include <type_traits>

namespace swarm::wire {
namespace {

static_assert(std::numeric_limits<double>::is_iec559, "doubles travel as IEEE-754 bits");

// A count or a bounded integer of at most `most` travels as a u8 when `most` < 256, else a u16.
constexpr bool fits_u8(std::size_t most) { return most < 256; }

// Writer and Reader have the same members, so that one function per struct (`code`, below)
// serves both: the Writer takes values const and appends them, the Reader fills them in.
class Writer {
 public:
  template <typename T>
  void number(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      le(static_cast<std::uint8_t>(v ? 1 : 0));
    } else if constexpr (std::is_floating_point_v<T>) {
      static_assert(sizeof(T) == sizeof(std::uint64_t), "f64 only");
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      le(bits);
    } else {
      le(static_cast<std::make_unsigned_t<T>>(v));
    }
  }
  template <typename E>
  void enumeration(const E& v, E) {
    le(static_cast<std::uint8_t>(v));
  }
  // An integer of at most `most` (and not negative).
  template <typename T>
  void bounded(const T& v, std::size_t most, const char* what) {
    if (v < 0 || static_cast<std::size_t>(v) > most) {
      throw std::length_error(std::string("wire: ") + what + ": " + std::to_string(v) +
                              " is not in [0, " + std::to_string(most) + "]");
    }
    put_count(static_cast<std::size_t>(v), most);
  }
  // The element count of a sequence or string of at most `most` elements.
  template <typename S>
  void size(const S& s, std::size_t most, const char* what) {
    if (s.size() > most) {
      throw std::length_error(std::string("wire: ") + what + ": " + std::to_string(s.size()) +
                              " is more than " + std::to_string(most));
    }
    put_count(s.size(), most);
  }
  // The elements of a string or byte sequence.
  template <typename S>
  void raw(const S& s) {
    out_.insert(out_.end(), s.begin(), s.end());
  }
  std::vector<std::uint8_t>& out() { return out_; }

 private:
  void put_count(std::size_t n, std::size_t most) {
    if (fits_u8(most)) {
      le(static_cast<std::uint8_t>(n));
    } else {
      le(static_cast<std::uint16_t>(n));
    }
  }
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
  template <typename T>
  void number(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      const std::uint8_t b = le<std::uint8_t>();
      if (b > 1) ok_ = false;
      v = b == 1;
    } else if constexpr (std::is_floating_point_v<T>) {
      const std::uint64_t bits = le<std::uint64_t>();
      std::memcpy(&v, &bits, sizeof v);
    } else {
      v = static_cast<T>(le<std::make_unsigned_t<T>>());
    }
  }
  template <typename E>
  void enumeration(E& v, E most) {
    const std::uint8_t b = le<std::uint8_t>();
    if (b > static_cast<std::uint8_t>(most)) ok_ = false;
    v = static_cast<E>(b);
  }
  template <typename T>
  void bounded(T& v, std::size_t most, const char*) {
    v = static_cast<T>(up_to(most));
  }
  template <typename S>
  void size(S& s, std::size_t most, const char*) {
    s.resize(count(most));
  }
  template <typename S>
  void raw(S& s) {
    // size() made sure the payload holds them.
    if (!s.empty()) std::memcpy(&s[0], p_, s.size());
    p_ += s.size();
  }

 private:
  // A count or bounded integer: 0 (and not ok) past `most`.
  std::size_t up_to(std::size_t most) {
    const std::size_t n = fits_u8(most) ? le<std::uint8_t>() : le<std::uint16_t>();
    if (n <= most) return n;
    ok_ = false;
    return 0;
  }
  std::size_t count(std::size_t most) {
    const std::size_t n = up_to(most);
    // Each element takes at least one byte: a count beyond the payload is a lie.
    if (n > static_cast<std::size_t>(end_ - p_)) {
      ok_ = false;
      return 0;
    }
    return n;
  }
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

// One field through `io` (a Writer or a Reader; v const for the Writer). A value travels by its
// type: an integer as itself (u8 ... u64, i32), a double as f64, a bool as one byte, a Vec2 as
// two f64, a struct by its own list.
template <typename IO, typename T>
void code_field(IO& io, const char*, T& v) {
  using V = std::remove_const_t<T>;
  if constexpr (std::is_arithmetic_v<V>) {
    io.number(v);
  } else if constexpr (std::is_same_v<V, Vec2>) {
    io.number(v.x());
    io.number(v.y());
  } else {
    code(io, v);
  }
}
// A bounded field: an enumeration as a u8 up to its last value `most`; an integer as a count;
// a sequence or a string as its count then its elements (with the further bounds).
template <typename IO, typename T, typename Most, typename... Rest>
void code_field(IO& io, const char* what, T& v, Most most, Rest... rest) {
  using V = std::remove_const_t<T>;
  if constexpr (std::is_enum_v<V>) {
    io.enumeration(v, most);
  } else if constexpr (std::is_integral_v<V>) {
    io.bounded(v, static_cast<std::size_t>(most), what);
  } else {
    io.size(v, static_cast<std::size_t>(most), what);
    if constexpr (sizeof(typename V::value_type) == 1) {
      io.raw(v);
    } else {
      for (auto& element : v) code_field(io, what, element, rest...);
    }
  }
}

// code(io, s): the struct s through io, field by field in the order of its list. A field called
// `tick` (a frame's, a command's) is not in the payload: it travels in the header.
#define SWARM_WIRE_FIELD(name) \
  if constexpr (std::string_view(#name) != "tick") code_field(io, #name, s.name);
#define SWARM_WIRE_BOUNDED(name, ...) code_field(io, #name, s.name, __VA_ARGS__);
#define SWARM_WIRE_CODE(Type, LIST)                                                     \
  template <typename IO, typename S>                                                    \
  std::enable_if_t<std::is_same_v<std::remove_const_t<S>, Type>> code(IO& io, S& s) { \
    LIST(SWARM_WIRE_FIELD, SWARM_WIRE_BOUNDED)                                          \
  }
SWARM_WIRE_CODE(Pose, SWARM_POSE_FIELDS)
SWARM_WIRE_CODE(ProximityReading, SWARM_PROXIMITY_READING_FIELDS)
SWARM_WIRE_CODE(NeighbourReading, SWARM_NEIGHBOUR_READING_FIELDS)
SWARM_WIRE_CODE(ReceivedMessage, SWARM_RECEIVED_MESSAGE_FIELDS)
SWARM_WIRE_CODE(CameraBlob, SWARM_CAMERA_BLOB_FIELDS)
SWARM_WIRE_CODE(SensorFrame, SWARM_SENSOR_FRAME_FIELDS)
SWARM_WIRE_CODE(ActuatorCommand, SWARM_ACTUATOR_COMMAND_FIELDS)
SWARM_WIRE_CODE(Telemetry, SWARM_TELEMETRY_FIELDS)
SWARM_WIRE_CODE(RobotSpec, SWARM_ROBOT_SPEC_FIELDS)
SWARM_WIRE_CODE(Hello, SWARM_WIRE_HELLO_FIELDS)
SWARM_WIRE_CODE(Config, SWARM_WIRE_CONFIG_FIELDS)
SWARM_WIRE_CODE(Ready, SWARM_WIRE_READY_FIELDS)
SWARM_WIRE_CODE(Command, SWARM_WIRE_COMMAND_FIELDS)
SWARM_WIRE_CODE(Bye, SWARM_WIRE_BYE_FIELDS)
#undef SWARM_WIRE_CODE
#undef SWARM_WIRE_BOUNDED
#undef SWARM_WIRE_FIELD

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
  code(r, body);
  if (!r.done()) return std::nullopt;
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
  if (const Bye* bye = std::get_if<Bye>(&message.body); bye && bye->reason.size() > kMaxReasonChars) {
    // A link can always end: a long reason is cut to its bound, not refused.
    Message cut = message;
    std::get<Bye>(cut.body).reason.resize(kMaxReasonChars);
    return encode(cut);
  }
  Writer w;
  w.out().resize(kHeaderBytes);
  std::visit([&](const auto& body) { code(w, body); }, message.body);
  std::vector<std::uint8_t>& out = w.out();
  const std::size_t payload = out.size() - kHeaderBytes;
  if (payload > kMaxPayloadBytes) {
    throw std::length_error("wire: payload of " + std::to_string(payload) + " bytes is more than " +
                            std::to_string(kMaxPayloadBytes));
  }
  Writer h;
  h.number(kMagic0);
  h.number(kMagic1);
  h.number(kVersion);
  h.number(static_cast<std::uint8_t>(message.type()));
  h.number(static_cast<std::uint32_t>(payload));
  h.number(message.sequence);
  h.number(message.tick);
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
