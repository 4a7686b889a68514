#pragma once
// Items of item sources as plain data: what the world holds, measures and the recorder read,
// and the DDS WorldState carries.

#include <cstdint>
#include <vector>

#include "swarm/robot/types.h"

namespace swarm {

/// One item of an item source.
struct Item {
  Vec2 position;                ///< world frame, m (the carrier's position while carried)
  int source = 0;               ///< index of the source it belongs to
  bool carried = false;         ///< held by a robot's gripper
  RobotId carrier = 0;          ///< who holds it, when carried
  std::uint64_t id = 0;         ///< stable identity: creation order from 0, never reused
};

/// Counts of what happened to items since the start of the run.
struct ItemStats {
  std::vector<std::uint64_t> retrieved;  ///< items dropped in the nest, per source
  std::vector<std::uint64_t> grabbed;    ///< items picked up, per source
  std::vector<std::uint64_t> spawned;    ///< items created (start and regeneration), per source
};

}  // namespace swarm
