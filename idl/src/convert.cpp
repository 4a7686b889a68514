#include "swarm/idl/convert.h"

#include <algorithm>
#include <type_traits>

namespace swarm::idl {
namespace {

// Each core struct and its DDS counterpart are tied by one `transfer` overload, made from the
// struct's field list (swarm/robot/fields.h) where it has one; the direction tag says which side
// is written. `ToDds` reads the core side only
// (the converters below take it const and cast that away for this one purpose).
struct ToDds {};
struct FromDds {};

// Numbers and flags of the same meaning (robot ids, ticks, speeds, counts).
template <typename A, typename B,
          typename = std::enable_if_t<std::is_arithmetic_v<A> && std::is_arithmetic_v<B>>>
void transfer(ToDds, A& core, B& dds) {
  dds = static_cast<B>(core);
}
template <typename A, typename B,
          typename = std::enable_if_t<std::is_arithmetic_v<A> && std::is_arithmetic_v<B>>>
void transfer(FromDds, A& core, B& dds) {
  core = static_cast<A>(dds);
}
// Enumerations travel as octets; an unknown value becomes the last one declared (`max`).
template <typename E, typename = std::enable_if_t<std::is_enum_v<E>>>
void transfer(ToDds, E& core, std::uint8_t& dds, E) {
  dds = static_cast<std::uint8_t>(core);
}
template <typename E, typename = std::enable_if_t<std::is_enum_v<E>>>
void transfer(FromDds, E& core, std::uint8_t& dds, E max) {
  core = static_cast<E>(std::min<int>(dds, static_cast<int>(max)));
}

// Byte and integer lists travel whole, as they always did: the sample's buffer is sized for
// every sequence at its IDL bound, so one over-long list still fits, and the receiver's checks
// (oversize_message, telemetry_problem) see its true length.
template <typename D>
void transfer(D, std::vector<std::uint8_t>& c, std::vector<std::uint8_t>& s, std::size_t = 0) {
  if constexpr (std::is_same_v<D, ToDds>) {
    s = c;
  } else {
    c = s;
  }
}
template <typename D>
void transfer(D, std::vector<std::int32_t>& c, swarm_dds::IntList& s, std::size_t) {
  if constexpr (std::is_same_v<D, ToDds>) {
    s.values(c);
  } else {
    c = s.values();
  }
}
// Other sequences: element by element, at most `bound` elements towards DDS (the IDL's bound);
// `element_bounds` are the elements' own.
template <typename D, typename A, typename B, typename... ElementBounds>
void transfer(D d, std::vector<A>& c, std::vector<B>& s, std::size_t bound = SIZE_MAX,
              ElementBounds... element_bounds) {
  if constexpr (std::is_same_v<D, ToDds>) {
    s.resize(std::min(c.size(), bound));
  } else {
    c.resize(s.size());
  }
  for (std::size_t i = 0; i < std::min(c.size(), s.size()); ++i) {
    if constexpr (std::is_arithmetic_v<A>) {
      if constexpr (std::is_same_v<D, ToDds>) {
        s[i] = static_cast<B>(c[i]);
      } else {
        c[i] = static_cast<A>(s[i]);
      }
    } else {
      transfer(d, c[i], s[i], element_bounds...);
    }
  }
}

// The structs of the robot interface and the comm model's counts, from their field lists
// (swarm/robot/fields.h): each field `name` of the core struct meets the DDS accessor of the
// same name.
#define SWARM_DDS_FIELD(name) transfer(d, c.name, s.name());
#define SWARM_DDS_BOUNDED(name, ...) transfer(d, c.name, s.name(), __VA_ARGS__);
#define SWARM_DDS_TRANSFER(Core, Dds, LIST)        \
  template <typename D>                            \
  void transfer(D d, Core& c, swarm_dds::Dds& s) { \
    LIST(SWARM_DDS_FIELD, SWARM_DDS_BOUNDED)       \
  }
SWARM_DDS_TRANSFER(Pose, Pose2, SWARM_POSE_FIELDS)
SWARM_DDS_TRANSFER(ProximityReading, ProximityReading, SWARM_PROXIMITY_READING_FIELDS)
SWARM_DDS_TRANSFER(NeighbourReading, NeighbourReading, SWARM_NEIGHBOUR_READING_FIELDS)
SWARM_DDS_TRANSFER(ReceivedMessage, ReceivedMessage, SWARM_RECEIVED_MESSAGE_FIELDS)
SWARM_DDS_TRANSFER(CameraBlob, CameraBlob, SWARM_CAMERA_BLOB_FIELDS)
SWARM_DDS_TRANSFER(Telemetry, ControllerTelemetry, SWARM_TELEMETRY_FIELDS)
SWARM_DDS_TRANSFER(SensorFrame, SensorFrame, SWARM_SENSOR_FRAME_FIELDS)
SWARM_DDS_TRANSFER(ActuatorCommand, ActuatorCommand, SWARM_ACTUATOR_COMMAND_FIELDS)
SWARM_DDS_TRANSFER(CommStats, CommCounts, SWARM_COMM_STATS_FIELDS)
#undef SWARM_DDS_TRANSFER
#undef SWARM_DDS_BOUNDED
#undef SWARM_DDS_FIELD

template <typename D>
void transfer(D d, CommRobot& c, swarm_dds::CommRobot& s) {
  transfer(d, c.id, s.id());
  transfer(d, c.pose, s.pose());
  transfer(d, c.radius_m, s.radius_m());
  transfer(d, c.message_range_m, s.message_range_m());
  if constexpr (std::is_same_v<D, ToDds>) {
    s.payload_bytes(static_cast<std::uint32_t>(std::max(0, c.payload_bytes)));
  } else {
    c.payload_bytes = static_cast<int>(s.payload_bytes());
  }
  transfer(d, c.sends, s.sends());
  transfer(d, c.message, s.message());
}
template <typename D>
void transfer(D d, WallSegment& c, swarm_dds::Segment& s) {
  transfer(d, c.a.x(), s.ax());
  transfer(d, c.a.y(), s.ay());
  transfer(d, c.b.x(), s.bx());
  transfer(d, c.b.y(), s.by());
}

// The core side of a conversion towards DDS, which ToDds only reads.
template <typename T>
T& read_only(const T& core) {
  return const_cast<T&>(core);
}

}  // namespace

void to_dds(const SensorFrame& in, std::uint64_t world_session, swarm_dds::SensorFrame& out) {
  transfer(ToDds{}, read_only(in), out);
  out.world_session(world_session);
}

SensorFrame from_dds(const swarm_dds::SensorFrame& in) {
  SensorFrame f;
  transfer(FromDds{}, f, read_only(in));
  return f;
}

void to_dds(const ActuatorCommand& in, const Telemetry& telemetry, std::uint64_t world_session,
            std::uint64_t agent_session, swarm_dds::ActuatorCommand& out) {
  transfer(ToDds{}, read_only(in), out);
  transfer(ToDds{}, read_only(telemetry), out.telemetry());
  out.world_session(world_session);
  out.agent_session(agent_session);
}

ActuatorCommand from_dds(const swarm_dds::ActuatorCommand& in, Telemetry& telemetry) {
  ActuatorCommand c;
  transfer(FromDds{}, c, read_only(in));
  transfer(FromDds{}, telemetry, read_only(in).telemetry());
  return c;
}

void to_dds(const std::vector<CommRobot>& robots, const std::vector<WallSegment>& walls,
            const std::vector<Telemetry>& telemetry, const std::vector<Item>& items,
            std::uint64_t world_session, Tick tick, swarm_dds::WorldState& out) {
  out.world_session(world_session);
  out.tick(tick);
  transfer(ToDds{}, read_only(robots), out.robots(), 4096);
  transfer(ToDds{}, read_only(walls), out.walls(), 4096);
  out.states().resize(out.robots().size());
  out.carrying().assign(out.robots().size(), false);
  for (std::size_t i = 0; i < out.states().size(); ++i) {
    out.states()[i] = i < telemetry.size() ? telemetry[i].state : 0;
  }
  out.items().clear();
  for (const Item& it : items) {
    if (out.items().size() == 16384) break;  // the IDL bound
    swarm_dds::ItemState s;
    s.x_m(it.position.x());
    s.y_m(it.position.y());
    s.source(static_cast<std::uint32_t>(std::max(0, it.source)));
    s.carried(it.carried);
    out.items().push_back(s);
    if (it.carried && it.carrier < out.carrying().size()) out.carrying()[it.carrier] = true;
  }
}

std::vector<CommRobot> comm_robots_from_dds(const swarm_dds::WorldState& in) {
  std::vector<CommRobot> out;
  transfer(FromDds{}, out, read_only(in).robots());
  return out;
}

std::vector<WallSegment> walls_from_dds(const swarm_dds::WorldState& in) {
  std::vector<WallSegment> out;
  transfer(FromDds{}, out, read_only(in).walls());
  return out;
}

void to_dds(const Deliveries& in, std::uint64_t world_session, Tick tick,
            swarm_dds::CommDeliveries& out) {
  out.world_session(world_session);
  out.tick(tick);
  out.inboxes().clear();
  for (std::size_t r = 0; r < in.inbox.size(); ++r) {
    if (in.inbox[r].empty()) continue;
    swarm_dds::Inbox box;
    box.receiver(static_cast<std::uint32_t>(r));
    transfer(ToDds{}, read_only(in.inbox[r]), box.messages(), 256);
    out.inboxes().push_back(std::move(box));
  }
  transfer(ToDds{}, read_only(in.stats), out.stats());
}

Deliveries from_dds(const swarm_dds::CommDeliveries& in, std::size_t robot_count) {
  Deliveries d;
  d.inbox.resize(robot_count);
  for (auto& box : read_only(in).inboxes()) {
    if (box.receiver() >= robot_count) continue;
    std::vector<ReceivedMessage> messages;
    transfer(FromDds{}, messages, box.messages());
    auto& inbox = d.inbox[box.receiver()];
    inbox.insert(inbox.end(), messages.begin(), messages.end());
  }
  transfer(FromDds{}, d.stats, read_only(in).stats());
  return d;
}

}  // namespace swarm::idl
