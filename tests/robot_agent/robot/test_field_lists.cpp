// The field lists beside the robot interface's structs (swarm/robot/fields.h) are what the DDS
// conversion, the firmware wire codec and the controllers' frame copy are made of. Every field
// is set here to a value of its own and checked by name, by hand: a field left out of a list (or
// listed twice in place of another) comes back with its default and fails.

#include <catch2/catch.hpp>

#include "swarm/firmware/wire.h"
#include "swarm/idl/convert.h"
#include "swarm/robot/types.h"

using namespace swarm;

namespace {

// Member by member, in declaration order.
SensorFrame distinct_frame() {
  return SensorFrame{11, 12, GroundColour::kBlack,
                     {{13.0, true, 14.0}},              // proximity
                     {{15, 16.0, 17.0}},                // neighbours
                     {{18, 19.0, 20.0, {21, 22}}},      // messages
                     {{23.0, 24.0}},                    // blobs
                     true, 25.0, 26.0, true, {27.0, 28.0, 29.0}};
}

void check_pose(const Pose& p, double x, double y, double theta) {
  CHECK(p.x_m == x);
  CHECK(p.y_m == y);
  CHECK(p.theta_rad == theta);
}

// Every field of distinct_frame() but the messages.
void check_frame_but_messages(const SensorFrame& g) {
  CHECK(g.robot_id == 11);
  CHECK(g.tick == 12);
  CHECK(g.ground == GroundColour::kBlack);
  REQUIRE(g.proximity.size() == 1);
  CHECK(g.proximity[0].angle_rad == 13.0);
  CHECK(g.proximity[0].detected);
  CHECK(g.proximity[0].distance_m == 14.0);
  REQUIRE(g.neighbours.size() == 1);
  CHECK(g.neighbours[0].id == 15);
  CHECK(g.neighbours[0].range_m == 16.0);
  CHECK(g.neighbours[0].bearing_rad == 17.0);
  REQUIRE(g.blobs.size() == 1);
  CHECK(g.blobs[0].range_m == 23.0);
  CHECK(g.blobs[0].bearing_rad == 24.0);
  CHECK(g.gripper_holding);
  CHECK(g.odometry_left_m == 25.0);
  CHECK(g.odometry_right_m == 26.0);
  CHECK(g.has_true_pose);
  check_pose(g.true_pose, 27.0, 28.0, 29.0);
}

void check_frame(const SensorFrame& g) {
  check_frame_but_messages(g);
  REQUIRE(g.messages.size() == 1);
  CHECK(g.messages[0].sender == 18);
  CHECK(g.messages[0].range_m == 19.0);
  CHECK(g.messages[0].bearing_rad == 20.0);
  CHECK(g.messages[0].payload == std::vector<std::uint8_t>{21, 22});
}

ActuatorCommand distinct_command() {
  return ActuatorCommand{31, 32, 33.0, 34.0, GripperAction::kDrop, true, {35, 36}};
}

Telemetry distinct_telemetry() { return Telemetry{41, true, {42.0, 43.0, 44.0}, {45.0, 46.0}, {{47, 48}, {49}}}; }

void check_command(const ActuatorCommand& d) {
  CHECK(d.robot_id == 31);
  CHECK(d.tick == 32);
  CHECK(d.left_mps == 33.0);
  CHECK(d.right_mps == 34.0);
  CHECK(d.gripper == GripperAction::kDrop);
  CHECK(d.broadcast);
  CHECK(d.message == std::vector<std::uint8_t>{35, 36});
}

void check_telemetry(const Telemetry& u) {
  CHECK(u.state == 41);
  CHECK(u.has_odometry);
  check_pose(u.odometry_pose, 42.0, 43.0, 44.0);
  CHECK(u.numbers == std::vector<double>{45.0, 46.0});
  CHECK(u.lists == std::vector<std::vector<std::int32_t>>{{47, 48}, {49}});
}

// `body` through the wire and back (the header's tick is `tick`).
template <typename T>
T wire_round_trip(const T& body, std::uint64_t tick = 0) {
  wire::Message m;
  m.sequence = 1;
  m.tick = tick;
  m.body = body;
  const std::vector<std::uint8_t> bytes = wire::encode(m);
  wire::StreamDecoder decoder;
  decoder.feed(bytes.data(), bytes.size());
  const std::optional<wire::Message> out = decoder.next();
  REQUIRE(out);
  REQUIRE(decoder.rejected().empty());
  return std::get<T>(out->body);
}

}  // namespace

TEST_CASE("every field of a sensor frame survives DDS, the wire and the controllers' copy",
          "[fields]") {
  const SensorFrame f = distinct_frame();
  SECTION("DDS") {
    swarm_dds::SensorFrame s;
    idl::to_dds(f, 1, s);
    check_frame(idl::from_dds(s));
  }
  SECTION("wire (the tick in the header)") { check_frame(wire_round_trip(f, f.tick)); }
  SECTION("copy_all_but_messages") {
    SensorFrame to;  // a frame of another tick, with messages of its own
    to.messages = {{1, 2.0, 3.0, {4}}, {5, 6.0, 7.0, {}}};
    to.proximity = {{}, {}, {}};
    copy_all_but_messages(f, to);
    check_frame_but_messages(to);
    CHECK(to.messages.empty());
  }
}

TEST_CASE("every field of a command and its telemetry survives DDS and the wire", "[fields]") {
  const ActuatorCommand c = distinct_command();
  const Telemetry t = distinct_telemetry();
  SECTION("DDS") {
    swarm_dds::ActuatorCommand s;
    idl::to_dds(c, t, 1, 2, s);
    Telemetry u;
    check_command(idl::from_dds(s, u));
    check_telemetry(u);
  }
  SECTION("wire (the tick in the header)") {
    const wire::Command out = wire_round_trip(wire::Command{c, t}, c.tick);
    check_command(out.command);
    check_telemetry(out.telemetry);
  }
}

TEST_CASE("every field of the wire's hello, config, ready and bye survives the wire", "[fields]") {
  const wire::Hello hello = wire_round_trip(wire::Hello{51, "epuck", "nss_naming", 52, 53, 54});
  CHECK(hello.robot_id == 51);
  CHECK(hello.robot_kind == "epuck");
  CHECK(hello.controller == "nss_naming");
  CHECK(hello.params_hash == 52);
  CHECK(hello.firmware_session == 53);
  CHECK(hello.link_nonce == 54);

  const wire::Config c{61, 62, "nss_foraging", R"({"p":63})", 64, 65, 66.0, true, 67.0,
                       RobotSpec{RobotKind::kEpuck, 68.0, 69.0, 70.0, 71.0, 72.0, 73, 74.0, 75.0,
                                 76.0, 77, 78.0, false, 79.0},
                       Vec2(80.0, 81.0), {Vec2(82.0, 83.0)}};
  const wire::Config g = wire_round_trip(c);
  CHECK(g.firmware_session == 61);
  CHECK(g.robot_id == 62);
  CHECK(g.controller == "nss_foraging");
  CHECK(g.params_json == c.params_json);
  CHECK(g.params_hash == 64);
  CHECK(g.run_seed == 65);
  CHECK(g.dt_s == 66.0);
  CHECK(g.realtime);
  CHECK(g.clock_speed == 67.0);
  CHECK(g.spec.kind == RobotKind::kEpuck);
  CHECK(g.spec.radius_m == 68.0);
  CHECK(g.spec.height_m == 69.0);
  CHECK(g.spec.wheel_base_m == 70.0);
  CHECK(g.spec.max_speed_mps == 71.0);
  CHECK(g.spec.mass_kg == 72.0);
  CHECK(g.spec.proximity_count == 73);
  CHECK(g.spec.proximity_range_m == 74.0);
  CHECK(g.spec.rab_range_m == 75.0);
  CHECK(g.spec.message_range_m == 76.0);
  CHECK(g.spec.payload_bytes == 77);
  CHECK(g.spec.camera_range_m == 78.0);
  CHECK_FALSE(g.spec.has_gripper);
  CHECK(g.spec.wheel_noise_sigma == 79.0);
  CHECK(g.true_nest == Vec2(80.0, 81.0));
  REQUIRE(g.true_sources.size() == 1);
  CHECK(g.true_sources[0] == Vec2(82.0, 83.0));

  const wire::Ready ready = wire_round_trip(wire::Ready{91, 92});
  CHECK(ready.firmware_session == 91);
  CHECK(ready.params_hash == 92);

  const wire::Bye bye = wire_round_trip(wire::Bye{wire::ByeReason::kFinished, "done"});
  CHECK(bye.code == wire::ByeReason::kFinished);
  CHECK(bye.reason == "done");
}
