// robot_gateway: takes robot K's place in a distributed run exactly as robot_agent does (the
// same agent shell: join, frames, commands, liveness) and relays frames and commands to and
// from the robot's firmware over the wire protocol (docs/firmware.md). The controller runs in
// the firmware, never here; the firmware gets its configuration in the hello exchange.

#include <signal.h>
#include <unistd.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <set>
#include <thread>

#include "swarm/agent/agent_shell.h"
#include "swarm/firmware/link.h"
#include "swarm/firmware/link_session.h"
#include "swarm/firmware/wire.h"

namespace {

using namespace swarm;
using Clock = std::chrono::steady_clock;

class GatewayDriver : public RobotDriver {
 public:
  GatewayDriver(std::unique_ptr<wire::Link> link, RobotId id)
      : link_(std::move(link)), id_(id), session_(wire::random_nonce()) {}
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
      c.firmware_session = session_.firmware_session();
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

  // Answers hello `h` (its firmware session, this gateway's nonce). Called with mutex_ held by
  // `lock`, which it releases.
  void answer_hello(const wire::Hello& h, std::unique_lock<std::mutex>& lock) {
    const wire::Hello a = session_.answer(h, id_, kind_, controller_, params_hash_);
    lock.unlock();
    send(wire::Message{0, 0, a});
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
        if (firmware_ok_ && (!present || session_.silent(now))) {
          gone = present ? "the firmware fell silent" : "the firmware left the link";
          firmware_ok_ = awaiting_ready_ = false;
          session_.gone();
          link_->release_peer();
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
    const auto now = Clock::now();
    if (auto* h = std::get_if<wire::Hello>(&m.body)) {
      if (controller_.empty()) return;  // the run's configuration is not in yet: it says it again
      switch (session_.classify(*h, now)) {
        case wire::GatewaySession::HelloKind::kAgain:
          session_.heard(now);
          answer_hello(*h, lock);  // its answer may have been lost
          return;
        case wire::GatewaySession::HelloKind::kStale:
          // Left behind by another gateway (its pty path reused, its UDP port taken over): it
          // gives up on this answer. It is not this run's firmware, whatever it says it is.
          if (told_stale_.insert(h->firmware_session).second) {
            spdlog::warn("robot {}: a firmware {:016x} of another gateway session (link nonce "
                         "{:016x}, this one's {:016x}) said hello on {}: telling it so, ignoring it",
                         id_, h->firmware_session, h->link_nonce, session_.nonce(), link_->describe());
          }
          answer_hello(*h, lock);
          return;
        case wire::GatewaySession::HelloKind::kSecond:
          if (told_second_.insert(h->firmware_session).second) {
            spdlog::error("robot {}: two firmwares on one link ({}): firmware {:016x} said hello "
                          "while firmware {:016x} is still heard; refusing the second",
                          id_, link_->describe(), h->firmware_session, session_.firmware_session());
          }
          return;
        case wire::GatewaySession::HelloKind::kNew: break;
      }
      const bool restarted = firmware_ok_;
      const std::string problem = hello_problem(*h);
      if (!problem.empty()) {
        lock.unlock();
        spdlog::error("robot {}: firmware refused: {}", id_, problem);
        send(wire::Message{0, 0, wire::Bye{wire::ByeReason::kRefused, problem}});
        shell_->fail(kExitAgentRefused, "firmware refused: " + problem);
        return;
      }
      session_.serve(*h, now);
      link_->bind_peer();  // UDP: only this firmware's address from now on
      firmware_ok_ = true;
      awaiting_ready_ = false;
      const std::string peer = link_->describe_peer();
      spdlog::info("robot {}: firmware {:016x} said hello on {}{} ({})", id_, h->firmware_session,
                   link_->describe(), peer.empty() ? "" : " from " + peer,
                   restarted ? "restarted: joining again with a fresh controller" : "it matches the run");
      answer_hello(*h, lock);
      if (restarted) shell_->controller_gone("the firmware restarted");
      return;
    }
    if (auto* r = std::get_if<wire::Ready>(&m.body)) {
      if (!firmware_ok_ || r->firmware_session != session_.firmware_session()) {
        // A configured firmware this gateway never answered (over UDP, one of a gateway that
        // was here before): the answer tells it that the link's gateway changed.
        if (r->firmware_session == 0) return;
        if (told_stale_.insert(r->firmware_session).second) {
          spdlog::warn("robot {}: a keep-alive of firmware {:016x}, which this gateway does not "
                       "serve: telling it so", id_, r->firmware_session);
        }
        wire::Hello unknown;
        unknown.firmware_session = r->firmware_session;
        answer_hello(unknown, lock);
        return;
      }
      session_.heard(now);
      if (!awaiting_ready_) return;  // a keep-alive
      awaiting_ready_ = false;
      lock.unlock();
      spdlog::info("robot {}: the firmware runs the configuration", id_);
      shell_->started();
      return;
    }
    if (auto* c = std::get_if<wire::Command>(&m.body)) {
      if (!firmware_ok_) return;
      session_.heard(now);
      lock.unlock();
      shell_->answer(c->command, c->telemetry);
      return;
    }
    if (auto* b = std::get_if<wire::Bye>(&m.body)) {
      if (!firmware_ok_) return;  // from no firmware this gateway serves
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
  wire::GatewaySession session_;  // this gateway's nonce, the firmware it serves
  std::set<std::uint64_t> told_stale_, told_second_;  // firmware sessions logged once
  wire::RejectionCounts logged_;  // relay thread only
};

// The pty link's path, removed by a signal that ends the gateway (SIGINT and SIGTERM end it
// cleanly, the link removing it; only SIGKILL leaves it, and swarm launch removes it then).
char g_link_path[4096] = {};

void remove_link_and_die(int sig) {
  if (g_link_path[0] != '\0') ::unlink(g_link_path);
  signal(sig, SIG_DFL);
  raise(sig);
}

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
  if (link.rfind("pty:", 0) == 0 && link.size() - 4 < sizeof g_link_path) {
    std::snprintf(g_link_path, sizeof g_link_path, "%s", link.c_str() + 4);
    for (const int sig : {SIGHUP, SIGQUIT, SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) {
      signal(sig, remove_link_and_die);
    }
  }
  GatewayDriver driver(std::move(l), options.id);
  return run_agent_shell(options, driver, "robot_gateway");
}
