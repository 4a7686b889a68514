#pragma once
// The one place where generated DDS types and the core structs meet.

#include <cstdint>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"
#include "swarm/robot/items.h"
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

/// The world at one tick -> WorldState sample: the comm model's input (robots, walls), each
/// robot's telemetry state and whether it carries an item, and the items.
void to_dds(const std::vector<CommRobot>& robots, const std::vector<WallSegment>& walls,
            const std::vector<Telemetry>& telemetry, const std::vector<Item>& items,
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

}  // namespace swarm::idl
