// robot_gateway: takes robot K's place in a distributed run exactly as robot_agent does (the
// same agent shell: join, frames, commands, liveness) and relays frames and commands to and
// from the robot's firmware over the wire protocol (docs/firmware.md). The controller runs in
// the firmware, never here; the firmware gets its configuration in the hello exchange.

#include <signal.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "swarm/agent/agent_shell.h"
#include "swarm/firmware/link.h"
#include "swarm/firmware/wire.h"

namespace {

using namespace swarm;
using Clock = std::chrono::steady_clock;

// A firmware silent this long (no command, no keep-alive) is taken for gone.
constexpr auto kFirmwareSilence = std::chrono::seconds(3);

class GatewayDriver : public RobotDriver {
 public:
  GatewayDriver(std::unique_ptr<wire::Link> link, RobotId id) : link_(std::move(link)), id_(id) {}
  ~GatewayDriver() override { stop_thread(); }

  void attach(AgentLink& shell) override {
    shell_ = &shell;
    thread_ = std::thread([this] { relay(); });
  }

  std::string accept(const Scenario& scenario, RobotId id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    kind_ = to_string(scenario.robots.spec.kind);
    controller_ = scenario.controller.name;
    params_ = scenario.controller.params;
    params_hash_ = wire::params_hash(params_);
    realtime_ = scenario.clock.mode == "realtime";
    clock_speed_ = scenario.clock.speed;
    (void)id;
    return {};  // the firmware's hello is checked against it when it comes
  }

  bool can_join() override {
    std::lock_guard<std::mutex> lock(mutex_);
    return firmware_ok_;
  }

  bool start(const ControllerContext& context, const Scenario&) override {
    wire::Config c;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      c.firmware_session = firmware_session_;
      awaiting_ready_ = true;
    }
    c.robot_id = context.robot_id;
    c.controller = controller_;
    c.params_json = context.params.dump();
    c.params_hash = wire::params_hash(context.params);
    c.run_seed = context.run_seed;
    c.dt_s = context.dt_s;
    c.realtime = realtime_;
    c.clock_speed = clock_speed_;
    c.spec = context.spec;
    c.true_nest = context.true_nest;
    c.true_sources = context.true_sources;
    send(wire::Message{0, 0, std::move(c)});
    spdlog::info("robot {}: configuration sent to the firmware; waiting for it to run", id_);
    return false;  // started() once the firmware says it is ready
  }

  bool step(const SensorFrame& frame, ActuatorCommand&, Telemetry&) override {
    send(wire::Message{0, frame.tick, frame});
    return false;  // the firmware's command comes back through the relay thread
  }

  void finished(bool run_complete) override {
    finishing_ = true;  // the firmware leaving now is no news
    send(wire::Message{0, 0, wire::Bye{run_complete ? wire::ByeReason::kFinished : wire::ByeReason::kShutdown,
                                       run_complete ? "run finished" : "gateway stopping"}});
    stop_thread();
    log_rejections(true);
  }

  bool reports_rejections() const override { return true; }
  std::string name() const override { return "robot_gateway"; }

 private:
  void send(wire::Message m) {
    std::lock_guard<std::mutex> lock(send_mutex_);
    link_->send(std::move(m));
  }

  void stop_thread() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  // Why a hello does not fit the run (empty: it does). Called with mutex_ held.
  std::string hello_problem(const wire::Hello& h) const {
    if (!h.robot_kind.empty() && h.robot_kind != kind_) {
      return "robot kind: the firmware is " + h.robot_kind + ", the run's robots are " + kind_;
    }
    if (!h.controller.empty() && h.controller != controller_) {
      return "controller: the firmware runs '" + h.controller + "', the run uses '" + controller_ + "'";
    }
    if (h.params_hash != 0 && h.params_hash != params_hash_) {
      char text[160];
      std::snprintf(text, sizeof text,
                    "parameters hash: the firmware expects %016llx, the run's is %016llx (%s)",
                    static_cast<unsigned long long>(h.params_hash),
                    static_cast<unsigned long long>(params_hash_), params_.dump().substr(0, 60).c_str());
      return text;
    }
    if (h.robot_id != wire::kAnyRobot && h.robot_id != id_) {
      return "robot id: the firmware is robot " + std::to_string(h.robot_id) + ", this gateway serves robot " +
             std::to_string(id_);
    }
    return {};
  }

  // Logs what the link dropped since the last time (all of it at the end).
  void log_rejections(bool total) {
    const wire::RejectionCounts& now = link_->rejected();
    if (now == logged_ && !total) return;
    std::string text;
    std::uint64_t sum = 0;
    for (const auto& [reason, count] : now) {
      text += (text.empty() ? "" : ", ") + reason + " " + std::to_string(count);
      sum += count;
    }
    if (sum > 0 || !total) {
      spdlog::warn("robot {}: {} {} bad wire message(s) from the firmware dropped: {}", id_,
                   total ? "in all," : "so far", sum, text);
    }
    logged_ = now;
  }

  // The relay thread: every message from the firmware, the firmware's presence.
  void relay() {
    while (!stop_) {
      std::optional<wire::Message> m = link_->receive(100);
      const bool present = link_->peer_present();
      const auto now = Clock::now();
      std::string gone;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (firmware_ok_ && (!present || now - heard_ > kFirmwareSilence)) {
          gone = present ? "the firmware fell silent" : "the firmware left the link";
          firmware_ok_ = awaiting_ready_ = false;
        }
      }
      if (!gone.empty() && !finishing_) shell_->controller_gone(gone);
      if (link_->rejected() != logged_) {
        log_rejections(false);
        shell_->report_rejections(link_->rejected());
      }
      if (m) handle(std::move(*m));
    }
  }

  void handle(wire::Message m) {
    std::unique_lock<std::mutex> lock(mutex_);
    heard_ = Clock::now();
    if (auto* h = std::get_if<wire::Hello>(&m.body)) {
      if (firmware_ok_ && h->firmware_session == firmware_session_) return;  // said again
      if (controller_.empty()) return;  // the run's configuration is not in yet: it says it again
      const bool restarted = firmware_ok_;
      const std::string problem = hello_problem(*h);
      if (!problem.empty()) {
        lock.unlock();
        spdlog::error("robot {}: firmware refused: {}", id_, problem);
        send(wire::Message{0, 0, wire::Bye{wire::ByeReason::kRefused, problem}});
        shell_->fail(kExitAgentRefused, "firmware refused: " + problem);
        return;
      }
      firmware_session_ = h->firmware_session;
      firmware_ok_ = true;
      awaiting_ready_ = false;
      lock.unlock();
      spdlog::info("robot {}: firmware {:016x} said hello on {} ({})", id_, h->firmware_session,
                   link_->describe(), restarted ? "restarted: joining again with a fresh controller" : "it matches the run");
      if (restarted) shell_->controller_gone("the firmware restarted");
      return;
    }
    if (auto* r = std::get_if<wire::Ready>(&m.body)) {
      if (!awaiting_ready_ || r->firmware_session != firmware_session_) return;  // a keep-alive
      awaiting_ready_ = false;
      lock.unlock();
      spdlog::info("robot {}: the firmware runs the configuration", id_);
      shell_->started();
      return;
    }
    if (auto* c = std::get_if<wire::Command>(&m.body)) {
      if (!firmware_ok_) return;
      lock.unlock();
      shell_->answer(c->command, c->telemetry);
      return;
    }
    if (auto* b = std::get_if<wire::Bye>(&m.body)) {
      lock.unlock();
      if (b->code == wire::ByeReason::kRefused) {
        spdlog::error("robot {}: the firmware refused the configuration: {}", id_, b->reason);
        shell_->fail(kExitAgentRefused, "the firmware refused the configuration: " + b->reason);
      } else {
        spdlog::warn("robot {}: the firmware says bye: {}", id_, b->reason);
      }
    }
  }

  std::unique_ptr<wire::Link> link_;
  RobotId id_;
  AgentLink* shell_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> finishing_{false};
  std::mutex send_mutex_;  // a leaf lock: link sends from the shell's and the relay's threads
  std::mutex mutex_;       // the state below; never held while calling the shell
  std::string kind_, controller_;
  nlohmann::json params_;
  std::uint64_t params_hash_ = 0;
  bool realtime_ = false;
  double clock_speed_ = 1.0;
  bool firmware_ok_ = false;     // a matching firmware said hello and is there
  bool awaiting_ready_ = false;  // a configuration went out; its ready not back yet
  std::uint64_t firmware_session_ = 0;
  Clock::time_point heard_{};
  wire::RejectionCounts logged_;  // relay thread only
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"swarmsim robot gateway: robot K's place in a run, relayed to its firmware"};
  AgentShellOptions options;
  add_agent_shell_options(app, options);
  std::string link;
  app.add_option("--link", link,
                 "The firmware's link: pty:PATH (a new pseudo-terminal, PATH linked to it), "
                 "serial:DEVICE or udp:HOST:PORT (bound here)")
      ->required();
  CLI11_PARSE(app, argc, argv);
  signal(SIGPIPE, SIG_IGN);
  std::unique_ptr<wire::Link> l;
  try {
    l = wire::open_link(link, wire::LinkEnd::kGateway);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "robot_gateway: %s\n", e.what());
    return 2;
  }
  GatewayDriver driver(std::move(l), options.id);
  return run_agent_shell(options, driver, "robot_gateway");
}
