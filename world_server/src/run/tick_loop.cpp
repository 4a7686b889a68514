#include "swarm/run/tick_loop.h"

#include <cmath>
#include <stdexcept>

namespace swarm {

TickLoop::TickLoop(const Scenario& scenario, const std::string& out_dir, RecordOptions record)
    : scenario_(scenario),
      world_(scenario),
      recorder_(scenario, out_dir, record),
      oracle_(needs_true_pose(scenario)) {
  deliveries_.inbox.resize(world_.robot_count());
  commands_.assign(world_.robot_count(), nullptr);
}

void TickLoop::sense(RobotId r, SensorFrame& frame) {
  world_.sense(r, frame);
  frame.messages = std::move(deliveries_.inbox[r]);
  frame.has_true_pose = oracle_;
  if (oracle_) frame.true_pose = world_.poses()[r];
}

void TickLoop::check_finite(Tick t) const {
  const std::vector<Pose>& poses = world_.poses();
  for (std::size_t r = 0; r < poses.size(); ++r) {
    const Pose& p = poses[r];
    if (std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.theta_rad)) continue;
    throw std::runtime_error("the physics step of tick " + std::to_string(t) +
                             " gave robot " + std::to_string(r) +
                             " a non-finite pose; the run is stopped (check the scenario's "
                             "robot and physics values)");
  }
}

void TickLoop::run(TickDriver& driver) {
  const std::size_t n = world_.robot_count();
  recorder_.observe(world_, CommStats{}, driver.telemetry());
  const Tick total = scenario_.ticks();
  for (Tick t = world_.tick(); t < total && !driver.stop() && !recorder_.done(); ++t) {
    // 1-2. Sense and control.
    driver.control(t, *this, commands_);
    // 3. Route this tick's messages on the true poses of t, beside 4. actuation and physics.
    driver.route(t, world_.comm_robots(commands_), world_.occluding_walls());
    world_.apply(commands_);
    world_.step();
    check_finite(t);
    next_.inbox.clear();
    next_.stats = CommStats{};
    if (!driver.deliveries(t, next_)) {
      ++ticks_without_deliveries_;
      next_ = Deliveries{};
    }
    next_.inbox.resize(n);
    std::swap(deliveries_, next_);
    recorder_.observe(world_, deliveries_.stats, driver.telemetry(), &deliveries_);
    driver.after_tick(t);
  }
}

nlohmann::json TickLoop::finish(double wall_time_s, const std::vector<Telemetry>& telemetry,
                                RunFaults faults, const nlohmann::json& extra) {
  faults.ticks_without_deliveries = ticks_without_deliveries_;
  return recorder_.finish(wall_time_s, telemetry, faults, extra);
}

}  // namespace swarm
