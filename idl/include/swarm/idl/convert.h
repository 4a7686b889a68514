#pragma once
// The one place where generated DDS types and the core structs meet.

#include <cstdint>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/control/controller.h"
#include "swarm/robot/types.h"
#include "swarm_types.h"

namespace swarm::idl {

/// Core sensor frame -> DDS sample of `world_session`.
void to_dds(const SensorFrame& in, std::uint64_t world_session, swarm_dds::SensorFrame& out);
/// DDS sample -> core sensor frame.
SensorFrame from_dds(const swarm_dds::SensorFrame& in);

/// Core command and the controller's telemetry -> DDS sample.
void to_dds(const ActuatorCommand& in, const Telemetry& telemetry, std::uint64_t world_session,
            std::uint64_t agent_session, swarm_dds::ActuatorCommand& out);
/// DDS sample -> core command (its telemetry into `telemetry`).
ActuatorCommand from_dds(const swarm_dds::ActuatorCommand& in, Telemetry& telemetry);

/// The comm model's input of one tick -> WorldState sample (carried items in `items`).
void to_dds(const std::vector<CommRobot>& robots, const std::vector<WallSegment>& walls,
            std::uint64_t world_session, Tick tick, swarm_dds::WorldState& out);
/// WorldState sample -> the comm model's robots.
std::vector<CommRobot> comm_robots_from_dds(const swarm_dds::WorldState& in);
/// WorldState sample -> the comm model's walls.
std::vector<WallSegment> walls_from_dds(const swarm_dds::WorldState& in);

/// Deliveries of one tick -> DDS sample (only non-empty inboxes travel).
void to_dds(const Deliveries& in, std::uint64_t world_session, Tick tick,
            swarm_dds::CommDeliveries& out);
/// DDS sample -> deliveries for `robot_count` robots; inboxes naming unknown robots are dropped.
Deliveries from_dds(const swarm_dds::CommDeliveries& in, std::size_t robot_count);

/// A robot's controller context (robot id aside) and the run -> RunConfig sample.
void to_dds(const ControllerContext& context, const std::string& controller, std::uint32_t robots,
            bool needs_true_pose, const CommParams& comm, std::uint64_t world_session,
            swarm_dds::RunConfig& out);
/// RunConfig sample -> robot `id`'s controller context.
ControllerContext context_from_dds(const swarm_dds::RunConfig& in, RobotId id);
/// RunConfig sample -> comm model parameters.
CommParams comm_params_from_dds(const swarm_dds::RunConfig& in);

/// Robot spec <-> JSON (every field).
nlohmann::json spec_to_json(const RobotSpec& spec);
/// JSON -> robot spec; missing fields keep the kind's defaults.
RobotSpec spec_from_json(const nlohmann::json& j);

}  // namespace swarm::idl
