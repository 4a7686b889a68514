// The firmware loop and the link backend of the hardware layer (swarm/firmware/firmware.h).

#include "swarm/firmware/firmware.h"

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "swarm/control/controller.h"
#include "swarm/firmware/link.h"
#include "swarm/firmware/link_session.h"

namespace swarm::firmware {
namespace {

using Clock = std::chrono::steady_clock;

void say(const char* format, const std::string& text) {
  std::fprintf(stderr, "robot_firmware: ");
  std::fprintf(stderr, format, text.c_str());
  std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

class LinkBody : public Body {
 public:
  LinkBody(std::string uri, Identity who, double give_up_s, FaultInjection faults)
      : uri_(std::move(uri)),
        who_(std::move(who)),
        give_up_s_(give_up_s),
        faults_(faults),
        session_(wire::random_nonce()) {
    // A bad URI is refused at once; an absent device or gateway is waited for.
    if (uri_.rfind("serial:", 0) != 0 && uri_.rfind("udp:", 0) != 0) {
      throw std::runtime_error("--link " + uri_ + ": expected serial:PATH or udp:HOST:PORT");
    }
    heard_ = Clock::now();
    serial_ = uri_.rfind("serial:", 0) == 0;
  }

  BodyEvent wait(int timeout_ms) override {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    BodyEvent e;
    do {
      if (std::chrono::duration<double>(Clock::now() - heard_).count() > give_up_s_) {
        e.kind = BodyEvent::Kind::kLost;
        e.reason = "no gateway heard on " + uri_ + " for " + std::to_string(give_up_s_) + " s";
        return e;
      }
      if (!link_ && !open()) {
        if (!gone_.empty()) {
          e.kind = BodyEvent::Kind::kLost;
          e.reason = gone_;
          return e;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      const auto now = Clock::now();
      // A serial line that is open and unbroken counts as a gateway there (it answers hellos
      // only once the run's configuration is in, which can take a large launch a minute);
      // over UDP only a message does.
      if (serial_) heard_ = now;
      if (!configured_ && now - last_hello_ > std::chrono::milliseconds(500)) {
        wire::Hello h{who_.robot_id, who_.robot_kind, who_.controller, who_.params_hash,
                      session_.session(), session_.link_nonce()};
        link_->send(wire::Message{0, 0, h});
        last_hello_ = now;
      }
      if (configured_ && now - last_ready_ > std::chrono::seconds(1)) send_ready();
      auto m = link_->receive(std::min(100, std::max(1, static_cast<int>(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count()))));
      if (link_->broken()) {
        link_.reset();
        configured_ = false;
        if (pty_) {
          // Only its gateway's exit closes a pty's other end, and a pseudo-terminal's number
          // is given to the next process that asks: the path may lead to another run's
          // gateway now (or soon), never back to this one's.
          say("link %s broke: its gateway left the pseudo-terminal", uri_);
          e.kind = BodyEvent::Kind::kLost;
          e.reason = "the gateway of " + uri_ + " is gone (a pseudo-terminal is never reopened)";
          return e;
        }
        say("link %s broke; reopening it", uri_);
        continue;
      }
      if (!m) continue;
      heard_ = Clock::now();
      if (auto* h = std::get_if<wire::Hello>(&m->body)) {
        const std::string why = session_.on_gateway_hello(*h);
        if (!why.empty()) {
          e.kind = BodyEvent::Kind::kLost;
          e.reason = why;
          return e;
        }
        continue;
      }
      if (auto* c = std::get_if<wire::Config>(&m->body)) {
        if (c->firmware_session != session_.session()) continue;  // another firmware's answer
        e.kind = BodyEvent::Kind::kConfigured;
        e.config = std::move(*c);
        robot_id_ = e.config.robot_id;
        return e;
      }
      if (auto* f = std::get_if<SensorFrame>(&m->body)) {
        if (!configured_) continue;
        e.kind = BodyEvent::Kind::kFrame;
        e.frame = std::move(*f);
        return e;
      }
      if (auto* b = std::get_if<wire::Bye>(&m->body)) {
        if (b->code == wire::ByeReason::kFinished) {
          e.kind = BodyEvent::Kind::kFinished;
          return e;
        }
        if (b->code == wire::ByeReason::kRefused) {
          e.kind = BodyEvent::Kind::kRefused;
          e.reason = b->reason;
          return e;
        }
        say("the gateway stopped (%s); waiting for it to come back", b->reason);
        configured_ = false;
      }
    } while (Clock::now() < deadline);
    return e;
  }

  void running(std::uint64_t params_hash) override {
    configured_ = true;
    params_hash_ = params_hash;
    send_ready();
  }

  void actuate(const ActuatorCommand& command, const Telemetry& telemetry) override {
    if (!link_) return;
    wire::Message m{0, command.tick, wire::Command{command, telemetry}};
    if (faults_.corrupt_at_tick >= 0 && command.tick == static_cast<Tick>(faults_.corrupt_at_tick)) {
      inject_faults(m);
    }
    last_command_ = wire::encode(wire::Message{link_->next_sequence(), m.tick, m.body});
    link_->send(std::move(m));
  }

  void refuse(const std::string& why) override {
    if (link_) link_->send(wire::Message{0, 0, wire::Bye{wire::ByeReason::kRefused, why}});
  }

 private:
  bool open() {
    try {
      const std::optional<dev_t> device = serial_device();
      if (device_ && device && *device != *device_) {
        gone_ = uri_ + " now names another device: the link's identity changed";
        return false;
      }
      link_ = wire::open_link(uri_, wire::LinkEnd::kFirmware);
      if (!device_ && device) {
        device_ = device;
        std::error_code ec;
        pty_ = std::filesystem::canonical(uri_.substr(7), ec).string().rfind("/dev/pts/", 0) == 0;
      }
      say("link %s open", link_->describe());
      last_hello_ = Clock::time_point{};
      return true;
    } catch (const std::exception& e) {
      if (Clock::now() - last_open_report_ > std::chrono::seconds(5)) {
        say("%s (retrying)", e.what());
        last_open_report_ = Clock::now();
      }
      return false;
    }
  }

  // The device a serial: URI names (nullopt: UDP, or not there).
  std::optional<dev_t> serial_device() const {
    struct stat st {};
    if (!serial_ || ::stat(uri_.c_str() + 7, &st) != 0) return std::nullopt;
    return st.st_rdev;
  }

  void send_ready() {
    link_->send(wire::Message{0, 0, wire::Ready{session_.session(), params_hash_}});
    last_ready_ = Clock::now();
  }

  // Before the command `m`: one message of each kind of bad input, each counted by the
  // gateway, none of which may change the run.
  void inject_faults(const wire::Message& m) {
    std::vector<std::uint8_t> good = wire::encode(wire::Message{link_->next_sequence() + 1000, m.tick, m.body});
    auto bad_crc = good;
    bad_crc[wire::kHeaderBytes] ^= 0x40;
    auto truncated = good;
    truncated.resize(wire::kHeaderBytes + 2);
    auto oversized = good;
    const std::uint32_t huge = wire::kMaxPayloadBytes + 1;
    std::memcpy(oversized.data() + 4, &huge, 4);
    oversized.resize(wire::kHeaderBytes);
    auto wrong_version = good;
    wrong_version[2] = wire::kVersion + 1;
    const std::vector<std::uint8_t> garbage = {0x00, 0x13, 0x37, 0xFF};
    // Each one followed by a keep-alive, so that the bytes skipped to resynchronise are not
    // taken for a second fault.
    for (const std::vector<std::uint8_t>* bytes :
         std::vector<const std::vector<std::uint8_t>*>{&bad_crc, &truncated, &oversized, &wrong_version, &garbage}) {
      link_->send_raw(*bytes);
      send_ready();
    }
    if (!last_command_.empty()) link_->send_raw(last_command_);  // replayed: out of order
    say("%s", "fault injection: sent one message of each kind of bad input");
  }

  std::string uri_;
  Identity who_;
  double give_up_s_;
  FaultInjection faults_;
  std::unique_ptr<wire::Link> link_;
  wire::FirmwareSession session_;  // this firmware's session, its gateway's nonce
  std::optional<dev_t> device_;    // the serial device first opened
  bool pty_ = false;               // it is a pseudo-terminal's slave
  std::string gone_;               // why the link cannot be reopened (empty: it can)
  std::uint64_t params_hash_ = 0;
  std::uint32_t robot_id_ = 0;
  bool configured_ = false;
  bool serial_ = false;  // a serial line (else UDP)
  std::vector<std::uint8_t> last_command_;
  Clock::time_point heard_, last_hello_{}, last_ready_{}, last_open_report_{};
};

}  // namespace

std::string config_problem(const wire::Config& config, const Identity& who) {
  if (!make_controller(config.controller)) {
    std::string names;
    for (const auto& n : controller_names()) names += (names.empty() ? "" : ", ") + n;
    return "controller '" + config.controller + "' is not built into this firmware (it has: " + names + ")";
  }
  if (!who.controller.empty() && who.controller != config.controller) {
    return "controller: the firmware runs '" + who.controller + "', the run uses '" + config.controller + "'";
  }
  if (!who.robot_kind.empty() && who.robot_kind != to_string(config.spec.kind)) {
    return "robot kind: the firmware is " + who.robot_kind + ", the run's robots are " + to_string(config.spec.kind);
  }
  if (who.robot_id != wire::kAnyRobot && who.robot_id != config.robot_id) {
    return "robot id: the firmware is robot " + std::to_string(who.robot_id) + ", the gateway serves robot " +
           std::to_string(config.robot_id);
  }
  const auto params = nlohmann::json::parse(config.params_json, nullptr, false);
  if (params.is_discarded() || !params.is_object()) return "the parameters are not a JSON object";
  const std::uint64_t hash = wire::params_hash(params);
  if (hash != config.params_hash) return "the parameters do not match their hash (damaged on the way)";
  if (who.params_hash != 0 && who.params_hash != hash) {
    char text[128];
    std::snprintf(text, sizeof text, "parameters hash: the firmware expects %016llx, the run's is %016llx",
                  static_cast<unsigned long long>(who.params_hash), static_cast<unsigned long long>(hash));
    return text;
  }
  return {};
}

int run_firmware(Body& body, const Identity& who, const std::atomic<bool>& stop) {
  std::unique_ptr<Controller> controller;
  wire::Config config;
  Telemetry telemetry;
  std::optional<SensorFrame> latest;  // realtime: the newest frame not stepped yet
  Clock::time_point next_step{};
  std::uint64_t steps = 0;
  while (!stop) {
    int wait_ms = 100;
    if (controller && config.realtime) {
      const auto now = Clock::now();
      if (now >= next_step) {
        // The firmware's own clock: one step per period, on the newest frame.
        if (latest) {
          ActuatorCommand c = controller->step(*latest);
          c.robot_id = config.robot_id;
          c.tick = latest->tick;
          controller->telemetry_into(telemetry);
          body.actuate(c, telemetry);
          latest.reset();
          ++steps;
        }
        const auto period = std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(config.dt_s / std::max(1e-6, config.clock_speed)));
        next_step = std::max(next_step + period, now);
      }
      wait_ms = static_cast<int>(std::max<long long>(
          1, std::chrono::duration_cast<std::chrono::milliseconds>(next_step - Clock::now()).count()));
    }
    BodyEvent e = body.wait(wait_ms);
    switch (e.kind) {
      case BodyEvent::Kind::kNone: break;
      case BodyEvent::Kind::kConfigured: {
        const std::string problem = config_problem(e.config, who);
        if (!problem.empty()) {
          say("configuration refused: %s", problem);
          body.refuse(problem);
          return kExitRefused;
        }
        config = std::move(e.config);
        ControllerContext ctx;
        ctx.robot_id = config.robot_id;
        ctx.spec = config.spec;
        ctx.run_seed = config.run_seed;
        ctx.dt_s = config.dt_s;
        ctx.params = nlohmann::json::parse(config.params_json);
        ctx.true_nest = config.true_nest;
        ctx.true_sources = config.true_sources;
        controller = make_controller(config.controller);  // a fresh one for every configuration
        controller->init(ctx);
        latest.reset();
        next_step = Clock::now();
        body.running(config.params_hash);
        say("running %s", "controller " + config.controller + " for robot " +
                               std::to_string(config.robot_id) +
                               (config.realtime ? " (realtime, own clock)" : " (lockstep)"));
        break;
      }
      case BodyEvent::Kind::kFrame: {
        if (!controller) break;
        if (config.realtime) {
          latest = std::move(e.frame);
          break;
        }
        ActuatorCommand c = controller->step(e.frame);
        c.robot_id = config.robot_id;
        c.tick = e.frame.tick;
        controller->telemetry_into(telemetry);
        body.actuate(c, telemetry);
        ++steps;
        break;
      }
      case BodyEvent::Kind::kFinished:
        say("run finished after %s steps", std::to_string(steps));
        return kExitFinished;
      case BodyEvent::Kind::kRefused:
        say("refused by the gateway: %s", e.reason);
        return kExitRefused;
      case BodyEvent::Kind::kLost:
        say("giving up: %s", e.reason);
        return kExitLinkLost;
    }
  }
  return 130;
}

std::unique_ptr<Body> make_link_body(const std::string& uri, const Identity& who, double give_up_s) {
  return std::make_unique<LinkBody>(uri, who, give_up_s, FaultInjection{});
}

std::unique_ptr<Body> make_link_body(const std::string& uri, const Identity& who, double give_up_s,
                                     const FaultInjection& faults) {
  return std::make_unique<LinkBody>(uri, who, give_up_s, faults);
}

}  // namespace swarm::firmware
