#include "swarm/run/simulation.h"

#include <chrono>
#include <stdexcept>

#include "swarm/comm/comm_model.h"
#include "swarm/control/controller.h"
#include "swarm/run/thread_pool.h"
#include "swarm/run/tick_loop.h"

namespace swarm {
namespace {

// The controllers in this process, stepped on the pool's threads; the comm model beside the
// physics step on worker 0.
class InProcessDriver : public TickDriver {
 public:
  InProcessDriver(const Scenario& scenario, std::size_t n, int threads, const RunOptions& options)
      : scenario_(scenario), options_(options), pool_(std::max(1, threads)), controllers_(n),
        frames_(n), commands_(n), telemetry_(n) {
    for (std::size_t r = 0; r < n; ++r) {
      controllers_[r] = make_controller(scenario.controller.name);
      if (!controllers_[r]) throw std::runtime_error("unknown controller " + scenario.controller.name);
      controllers_[r]->init(controller_context(scenario, static_cast<RobotId>(r)));
      controllers_[r]->telemetry_into(telemetry_[r]);
    }
  }
  int threads() const { return pool_.size(); }

  void control(Tick t, TickLoop& loop, std::vector<const ActuatorCommand*>& commands) override {
    pool_.parallel_for(controllers_.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r < end; ++r) {
        loop.sense(static_cast<RobotId>(r), frames_[r]);
        commands_[r] = controllers_[r]->step(frames_[r]);
        commands_[r].robot_id = static_cast<RobotId>(r);
        commands_[r].tick = t;
        commands[r] = &commands_[r];
        // A controller only changes in step(): its telemetry for this tick is ready now.
        controllers_[r]->telemetry_into(telemetry_[r]);
      }
    });
  }
  const std::vector<Telemetry>& telemetry() const override { return telemetry_; }
  void route(Tick t, std::vector<CommRobot> senders, const std::vector<WallSegment>& walls) override {
    senders_ = std::move(senders);
    pool_.run_async([this, t, &walls] {
      routed_ = route_messages(scenario_.comm, senders_, walls, scenario_.seed, t);
    });
  }
  bool deliveries(Tick, Deliveries& out) override {
    pool_.wait();
    std::swap(out, routed_);
    return true;
  }
  void after_tick(Tick t) override {
    if (options_.on_progress) options_.on_progress(t + 1, scenario_.ticks());
  }

 private:
  const Scenario& scenario_;
  const RunOptions& options_;
  ThreadPool pool_;
  std::vector<std::unique_ptr<Controller>> controllers_;
  std::vector<SensorFrame> frames_;
  std::vector<ActuatorCommand> commands_;
  std::vector<Telemetry> telemetry_;
  std::vector<CommRobot> senders_;
  Deliveries routed_;
};

}  // namespace

nlohmann::json run_in_process(const Scenario& scenario, const RunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  TickLoop loop(scenario, options.out_dir, RecordOptions{options.record_mcap, options.record});
  InProcessDriver driver(scenario, loop.world().robot_count(), options.threads, options);
  loop.run(driver);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return loop.finish(wall, driver.telemetry(), RunFaults{}, {{"threads", driver.threads()}});
}

}  // namespace swarm
