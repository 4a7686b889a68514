#include "swarm/world/simulation.h"

#include <chrono>
#include <stdexcept>

#include "swarm/comm/comm_model.h"
#include "swarm/control/controller.h"
#include "swarm/world/run_output.h"
#include "swarm/world/thread_pool.h"
#include "swarm/world/world.h"

namespace swarm {

ControllerContext controller_context(const Scenario& scenario, RobotId id) {
  ControllerContext ctx;
  ctx.robot_id = id;
  ctx.spec = scenario.robots.spec;
  ctx.run_seed = scenario.seed;
  ctx.dt_s = scenario.dt_s;
  ctx.params = scenario.controller.params;
  ctx.true_nest = scenario.nest.center;
  for (const SourceConfig& s : scenario.sources) ctx.true_sources.push_back(s.center);
  return ctx;
}

bool needs_true_pose(const Scenario& scenario) {
  auto probe = make_controller(scenario.controller.name);
  if (!probe) return false;
  probe->init(controller_context(scenario, 0));
  return probe->needs_true_pose();
}

nlohmann::json run_in_process(const Scenario& scenario, const RunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  World world(scenario);
  const std::size_t n = world.robot_count();

  std::vector<std::unique_ptr<Controller>> controllers(n);
  for (std::size_t r = 0; r < n; ++r) {
    controllers[r] = make_controller(scenario.controller.name);
    if (!controllers[r]) throw std::runtime_error("unknown controller " + scenario.controller.name);
    controllers[r]->init(controller_context(scenario, static_cast<RobotId>(r)));
  }

  ThreadPool pool(std::max(1, options.threads));
  RunRecorder recorder(scenario, options.out_dir, options.record);
  std::vector<SensorFrame> frames(n);
  std::vector<ActuatorCommand> commands(n);
  std::vector<const ActuatorCommand*> command_ptrs(n);
  for (std::size_t r = 0; r < n; ++r) command_ptrs[r] = &commands[r];
  std::vector<Telemetry> telemetry(n);
  const bool oracle = needs_true_pose(scenario);
  Deliveries deliveries;   // routed during tick t-1, folded into the frames of tick t
  deliveries.inbox.resize(n);
  Deliveries next;

  for (std::size_t r = 0; r < n; ++r) controllers[r]->telemetry_into(telemetry[r]);
  recorder.observe(world, CommStats{}, telemetry);

  const Tick total = scenario.ticks();
  for (Tick t = 0; t < total; ++t) {
    // 1-2. Sense and control, robots split over the threads.
    pool.parallel_for(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r < end; ++r) {
        world.sense(static_cast<RobotId>(r), frames[r]);
        frames[r].messages = std::move(deliveries.inbox[r]);
        frames[r].has_true_pose = oracle;
        if (oracle) frames[r].true_pose = world.poses()[r];
        commands[r] = controllers[r]->step(frames[r]);
        commands[r].robot_id = static_cast<RobotId>(r);
        commands[r].tick = t;
        // A controller only changes in step(): its telemetry for this tick is ready now.
        controllers[r]->telemetry_into(telemetry[r]);
      }
    });
    // 3. Route this tick's messages on the true poses of t, beside 4. actuation and physics.
    std::vector<CommRobot> senders = world.comm_robots(command_ptrs);
    pool.run_async([&] {
      next = route_messages(scenario.comm, senders, world.occluding_walls(), scenario.seed, t);
    });
    world.apply(command_ptrs);
    world.step();
    pool.wait();
    std::swap(deliveries, next);

    recorder.observe(world, deliveries.stats, telemetry);
    if (options.on_progress) options.on_progress(t + 1, total);
  }

  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return recorder.finish(wall, world, telemetry, RunFaults{}, {{"threads", pool.size()}});
}

}  // namespace swarm
