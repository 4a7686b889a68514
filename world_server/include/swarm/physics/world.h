#pragma once
// The world core: Box2D bodies, painted areas, items, sensor models and actuators.
// Plain C++ of plain data; the in-process runner and the DDS world server both drive it.

#include <cstdint>
#include <memory>
#include <vector>

#include "swarm/comm/comm_model.h"
#include "swarm/comm/spatial_grid.h"
#include "swarm/robot/random.h"
#include "swarm/robot/types.h"
#include "swarm/robot/items.h"
#include "swarm/scenario/scenario.h"

namespace swarm {

/// The simulated world of one run.
class World {
 public:
  /// Builds the world of `scenario`: walls, areas, robots at their start poses, items.
  explicit World(const Scenario& scenario);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// The scenario this world was built from.
  const Scenario& scenario() const { return scenario_; }
  /// Number of robots.
  std::size_t robot_count() const { return poses_.size(); }
  /// Current tick (0 at start; step() advances it).
  Tick tick() const { return tick_; }
  /// True poses of every robot at the current tick, by robot id, world frame.
  const std::vector<Pose>& poses() const { return poses_; }
  /// Every item present (on the ground or carried), in creation order.
  const std::vector<Item>& items() const { return items_; }
  /// Item counts per source.
  const ItemStats& item_stats() const { return item_stats_; }
  /// Ground colour at a world point (nest black, painted source grey, else white).
  GroundColour ground_at(const Vec2& p) const;
  /// Index of the item robot r carries, or -1.
  int carried_item(RobotId r) const { return carrying_[r]; }

  /// Fills robot r's sensor frame for the current tick (everything but messages). Thread-safe
  /// for concurrent calls with different frames; must not overlap apply()/step().
  void sense(RobotId r, SensorFrame& frame) const;

  /// Applies the commands of the current tick: wheel speeds (clamped, with noise), gripper.
  /// `commands[r]` is robot r's; a robot without a command (nullptr) stops.
  void apply(const std::vector<const ActuatorCommand*>& commands);
  /// Steps physics by one tick (all substeps) and regenerates items; tick() + 1.
  void step();

  /// The comm model's view of the current tick: poses, bodies, ranges and broadcasts.
  std::vector<CommRobot> comm_robots(const std::vector<const ActuatorCommand*>& commands) const;
  /// Wall segments that can block line of sight (none for a convex arena with robots inside).
  const std::vector<WallSegment>& occluding_walls() const { return occluding_walls_; }

 private:
  struct Physics;
  double grid_cell_m() const;
  void build_robot_grid();
  void build_item_grid();
  Vec2 draw_item_position(int source, Rng& rng) const;
  bool spawn_item(int source, Rng& rng);
  void remove_item(int index);

  Scenario scenario_;
  std::unique_ptr<Physics> physics_;
  Tick tick_ = 0;
  std::vector<Pose> poses_;
  std::vector<std::pair<double, double>> applied_mps_;    // left, right after noise
  std::vector<std::pair<double, double>> commanded_mps_;  // left, right as commanded (clamped)
  struct Drive {
    double v, w, cos_half, sin_half;  // m/s, rad/s, rotation by half a sub-step's turn
  };
  std::vector<Drive> drive_;  // per robot, for the sub-steps of one tick
  std::vector<Rng> wheel_rngs_;
  Rng item_rng_;
  std::vector<Item> items_;
  std::uint64_t next_item_id_ = 0;
  std::vector<int> carrying_;  // per robot: item index or -1
  ItemStats item_stats_;
  std::vector<WallSegment> walls_;           // physical wall segments
  std::vector<WallSegment> occluding_walls_;

  // Grids over robots and ground items, rebuilt each tick for neighbour queries.
  std::vector<Vec2> robot_points_;
  std::vector<Vec2> item_points_;
  std::vector<int> item_point_ids_;  // item_points_[k] is items_[item_point_ids_[k]]
  SpatialGrid robot_grid_;
  SpatialGrid item_grid_;
  std::vector<Vec2> sensor_dirs_;
  double max_item_radius_m_ = 0.0;  // proximity sensor directions, robot frame
};

}  // namespace swarm
