#include "swarm/idl/convert.h"

#include <algorithm>

namespace swarm::idl {
namespace {

swarm_dds::Pose2 pose_to(const Pose& p) {
  swarm_dds::Pose2 out;
  out.x_m(p.x_m);
  out.y_m(p.y_m);
  out.theta_rad(p.theta_rad);
  return out;
}
Pose pose_from(const swarm_dds::Pose2& p) { return Pose{p.x_m(), p.y_m(), p.theta_rad()}; }

swarm_dds::ReceivedMessage message_to(const ReceivedMessage& m) {
  swarm_dds::ReceivedMessage out;
  out.sender(m.sender);
  out.range_m(m.range_m);
  out.bearing_rad(m.bearing_rad);
  out.payload(m.payload);
  return out;
}
ReceivedMessage message_from(const swarm_dds::ReceivedMessage& m) {
  return ReceivedMessage{m.sender(), m.range_m(), m.bearing_rad(), m.payload()};
}

}  // namespace

void to_dds(const SensorFrame& in, std::uint64_t world_session, swarm_dds::SensorFrame& out) {
  out.robot_id(in.robot_id);
  out.world_session(world_session);
  out.tick(in.tick);
  out.ground(static_cast<std::uint8_t>(in.ground));
  out.proximity().clear();
  for (const auto& p : in.proximity) {
    swarm_dds::ProximityReading r;
    r.angle_rad(p.angle_rad);
    r.detected(p.detected);
    r.distance_m(p.distance_m);
    out.proximity().push_back(r);
  }
  out.neighbours().clear();
  for (const auto& n : in.neighbours) {
    swarm_dds::NeighbourReading r;
    r.id(n.id);
    r.range_m(n.range_m);
    r.bearing_rad(n.bearing_rad);
    out.neighbours().push_back(r);
  }
  out.messages().clear();
  for (const auto& m : in.messages) out.messages().push_back(message_to(m));
  out.blobs().clear();
  for (const auto& b : in.blobs) {
    swarm_dds::CameraBlob r;
    r.range_m(b.range_m);
    r.bearing_rad(b.bearing_rad);
    out.blobs().push_back(r);
  }
  out.gripper_holding(in.gripper_holding);
  out.odometry_left_m(in.odometry_left_m);
  out.odometry_right_m(in.odometry_right_m);
  out.has_true_pose(in.has_true_pose);
  out.true_pose(pose_to(in.true_pose));
}

SensorFrame from_dds(const swarm_dds::SensorFrame& in) {
  SensorFrame f;
  f.robot_id = in.robot_id();
  f.tick = in.tick();
  f.ground = static_cast<GroundColour>(std::min<int>(in.ground(), 2));
  for (const auto& p : in.proximity()) {
    f.proximity.push_back(ProximityReading{p.angle_rad(), p.detected(), p.distance_m()});
  }
  for (const auto& n : in.neighbours()) {
    f.neighbours.push_back(NeighbourReading{n.id(), n.range_m(), n.bearing_rad()});
  }
  for (const auto& m : in.messages()) f.messages.push_back(message_from(m));
  for (const auto& b : in.blobs()) f.blobs.push_back(CameraBlob{b.range_m(), b.bearing_rad()});
  f.gripper_holding = in.gripper_holding();
  f.odometry_left_m = in.odometry_left_m();
  f.odometry_right_m = in.odometry_right_m();
  f.has_true_pose = in.has_true_pose();
  f.true_pose = pose_from(in.true_pose());
  return f;
}

void to_dds(const ActuatorCommand& in, const Telemetry& telemetry, std::uint64_t world_session,
            std::uint64_t agent_session, swarm_dds::ActuatorCommand& out) {
  out.robot_id(in.robot_id);
  out.world_session(world_session);
  out.agent_session(agent_session);
  out.tick(in.tick);
  out.left_mps(in.left_mps);
  out.right_mps(in.right_mps);
  out.gripper(static_cast<std::uint8_t>(in.gripper));
  out.broadcast(in.broadcast);
  out.message(in.message);
  swarm_dds::ControllerTelemetry& t = out.telemetry();
  t.state(telemetry.state.substr(0, 32));
  t.has_odometry(telemetry.has_odometry);
  t.odometry_pose(pose_to(telemetry.odometry_pose));
  t.estimates().clear();
  for (const auto& e : telemetry.estimates) {
    if (t.estimates().size() >= 8) break;
    swarm_dds::AreaEstimate a;
    a.area(e.area.substr(0, 16));
    a.x_m(e.x_m);
    a.y_m(e.y_m);
    a.confidence(e.confidence);
    t.estimates().push_back(a);
  }
  t.round_trips(telemetry.round_trips);
}

ActuatorCommand from_dds(const swarm_dds::ActuatorCommand& in, Telemetry& telemetry) {
  ActuatorCommand c;
  c.robot_id = in.robot_id();
  c.tick = in.tick();
  c.left_mps = in.left_mps();
  c.right_mps = in.right_mps();
  c.gripper = static_cast<GripperAction>(std::min<int>(in.gripper(), 2));
  c.broadcast = in.broadcast();
  c.message = in.message();
  const swarm_dds::ControllerTelemetry& t = in.telemetry();
  telemetry.state = t.state().to_string();
  telemetry.has_odometry = t.has_odometry();
  telemetry.odometry_pose = pose_from(t.odometry_pose());
  telemetry.estimates.clear();
  for (const auto& e : t.estimates()) {
    telemetry.estimates.push_back(AreaEstimate{e.area().to_string(), e.x_m(), e.y_m(), e.confidence()});
  }
  telemetry.round_trips = t.round_trips();
  return c;
}

void to_dds(const std::vector<CommRobot>& robots, const std::vector<WallSegment>& walls,
            std::uint64_t world_session, Tick tick, swarm_dds::WorldState& out) {
  out.world_session(world_session);
  out.tick(tick);
  out.robots().resize(robots.size());
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const CommRobot& r = robots[i];
    swarm_dds::CommRobot& o = out.robots()[i];
    o.id(r.id);
    o.pose(pose_to(r.pose));
    o.radius_m(r.radius_m);
    o.message_range_m(r.message_range_m);
    o.payload_bytes(static_cast<std::uint32_t>(std::max(0, r.payload_bytes)));
    o.sends(r.sends);
    o.message(r.message);
  }
  out.walls().clear();
  for (const auto& w : walls) {
    swarm_dds::Segment s;
    s.ax(w.a.x());
    s.ay(w.a.y());
    s.bx(w.b.x());
    s.by(w.b.y());
    out.walls().push_back(s);
  }
}

std::vector<CommRobot> comm_robots_from_dds(const swarm_dds::WorldState& in) {
  std::vector<CommRobot> out;
  out.reserve(in.robots().size());
  for (const auto& r : in.robots()) {
    CommRobot c;
    c.id = r.id();
    c.pose = pose_from(r.pose());
    c.radius_m = r.radius_m();
    c.message_range_m = r.message_range_m();
    c.payload_bytes = static_cast<int>(r.payload_bytes());
    c.sends = r.sends();
    c.message = r.message();
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<WallSegment> walls_from_dds(const swarm_dds::WorldState& in) {
  std::vector<WallSegment> out;
  for (const auto& s : in.walls()) out.push_back({Vec2(s.ax(), s.ay()), Vec2(s.bx(), s.by())});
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
    for (const auto& m : in.inbox[r]) {
      if (box.messages().size() >= 256) break;  // the IDL bound
      box.messages().push_back(message_to(m));
    }
    out.inboxes().push_back(std::move(box));
  }
  swarm_dds::CommCounts& s = out.stats();
  s.sent(in.stats.sent);
  s.rejected_oversize(in.stats.rejected_oversize);
  s.delivered(in.stats.delivered);
  s.occluded(in.stats.occluded);
  s.collided(in.stats.collided);
  s.dropped(in.stats.dropped);
}

Deliveries from_dds(const swarm_dds::CommDeliveries& in, std::size_t robot_count) {
  Deliveries d;
  d.inbox.resize(robot_count);
  for (const auto& box : in.inboxes()) {
    if (box.receiver() >= robot_count) continue;
    auto& inbox = d.inbox[box.receiver()];
    for (const auto& m : box.messages()) inbox.push_back(message_from(m));
  }
  const swarm_dds::CommCounts& s = in.stats();
  d.stats.sent = s.sent();
  d.stats.rejected_oversize = s.rejected_oversize();
  d.stats.delivered = s.delivered();
  d.stats.occluded = s.occluded();
  d.stats.collided = s.collided();
  d.stats.dropped = s.dropped();
  return d;
}

nlohmann::json spec_to_json(const RobotSpec& s) {
  return {{"kind", to_string(s.kind)},
          {"radius_m", s.radius_m},
          {"height_m", s.height_m},
          {"wheel_base_m", s.wheel_base_m},
          {"max_speed_mps", s.max_speed_mps},
          {"mass_kg", s.mass_kg},
          {"proximity_count", s.proximity_count},
          {"proximity_range_m", s.proximity_range_m},
          {"rab_range_m", s.rab_range_m},
          {"message_range_m", s.message_range_m},
          {"payload_bytes", s.payload_bytes},
          {"camera_range_m", s.camera_range_m},
          {"has_gripper", s.has_gripper},
          {"wheel_noise_sigma", s.wheel_noise_sigma}};
}

RobotSpec spec_from_json(const nlohmann::json& j) {
  RobotSpec s = default_robot_spec(
      robot_kind_from_string(j.value("kind", std::string("marxbot"))).value_or(RobotKind::kMarxbot));
  s.radius_m = j.value("radius_m", s.radius_m);
  s.height_m = j.value("height_m", s.height_m);
  s.wheel_base_m = j.value("wheel_base_m", s.wheel_base_m);
  s.max_speed_mps = j.value("max_speed_mps", s.max_speed_mps);
  s.mass_kg = j.value("mass_kg", s.mass_kg);
  s.proximity_count = j.value("proximity_count", s.proximity_count);
  s.proximity_range_m = j.value("proximity_range_m", s.proximity_range_m);
  s.rab_range_m = j.value("rab_range_m", s.rab_range_m);
  s.message_range_m = j.value("message_range_m", s.message_range_m);
  s.payload_bytes = j.value("payload_bytes", s.payload_bytes);
  s.camera_range_m = j.value("camera_range_m", s.camera_range_m);
  s.has_gripper = j.value("has_gripper", s.has_gripper);
  s.wheel_noise_sigma = j.value("wheel_noise_sigma", s.wheel_noise_sigma);
  return s;
}

void to_dds(const ControllerContext& context, const std::string& controller, std::uint32_t robots,
            bool needs_true_pose, const CommParams& comm, std::uint64_t world_session,
            swarm_dds::RunConfig& out) {
  out.world_session(world_session);
  out.seed(context.run_seed);
  out.dt_s(context.dt_s);
  out.robot_count(robots);
  out.controller(controller);
  out.params_json(context.params.dump());
  out.spec_json(spec_to_json(context.spec).dump());
  out.true_nest(pose_to(Pose{context.true_nest.x(), context.true_nest.y(), 0.0}));
  out.true_sources().clear();
  for (const Vec2& s : context.true_sources) out.true_sources().push_back(pose_to(Pose{s.x(), s.y(), 0.0}));
  out.needs_true_pose(needs_true_pose);
  out.comm_json(nlohmann::json{{"enabled", comm.enabled},
                               {"occlusion", comm.occlusion},
                               {"range_noise_sigma_m", comm.range_noise_sigma_m},
                               {"bearing_noise_sigma_rad", comm.bearing_noise_sigma_rad},
                               {"drop_probability", comm.drop_probability},
                               {"collisions", to_string(comm.collisions)},
                               {"capacity", comm.capacity}}
                    .dump());
}

ControllerContext context_from_dds(const swarm_dds::RunConfig& in, RobotId id) {
  ControllerContext c;
  c.robot_id = id;
  c.spec = spec_from_json(nlohmann::json::parse(in.spec_json().to_string()));
  c.run_seed = in.seed();
  c.dt_s = in.dt_s();
  c.params = nlohmann::json::parse(in.params_json().to_string());
  c.true_nest = Vec2(in.true_nest().x_m(), in.true_nest().y_m());
  for (const auto& s : in.true_sources()) c.true_sources.emplace_back(s.x_m(), s.y_m());
  return c;
}

CommParams comm_params_from_dds(const swarm_dds::RunConfig& in) {
  const nlohmann::json j = nlohmann::json::parse(in.comm_json().to_string());
  CommParams p;
  p.enabled = j.at("enabled").get<bool>();
  p.occlusion = j.at("occlusion").get<bool>();
  p.range_noise_sigma_m = j.at("range_noise_sigma_m").get<double>();
  p.bearing_noise_sigma_rad = j.at("bearing_noise_sigma_rad").get<double>();
  p.drop_probability = j.at("drop_probability").get<double>();
  p.collisions = collision_model_from_string(j.at("collisions").get<std::string>());
  p.capacity = j.at("capacity").get<int>();
  return p;
}

}  // namespace swarm::idl
