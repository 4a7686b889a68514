#pragma once
// A test-only controller ("test_beacon") and measure ("test_beacon_counts"), registered through
// the public registries by whoever includes this header: the test process (in-process runs) and
// the plugin agent and world executables built from tests/support (distributed runs). No core
// file names them: this is how a study adds its own.

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "swarm/control/controller.h"
#include "swarm/run/measure.h"

namespace swarm_test {

/// Drives forward, turning every `turn_every` ticks for a while; broadcasts its id (2 bytes);
/// reports how many messages it heard this tick and from whom.
class BeaconController : public swarm::Controller {
 public:
  std::vector<swarm::ParamSpec> parameters() const override {
    return {swarm::number_param("speed_mps", 0.2, 0.0, 0.3, "m/s", "forward speed"),
            swarm::integer_param("turn_every", 20, 1, 1000, "steps", "ticks between turns")};
  }
  swarm::TelemetrySpec telemetry_spec() const override {
    swarm::TelemetrySpec spec;
    spec.states = {"forward", "turning"};
    spec.numbers = {{"heard", 0, 256, 0, "", "messages heard this tick"}};
    spec.lists = {{"senders", 0, 4095, 8, "", "ids of the first senders heard this tick"}};
    return spec;
  }
  std::vector<std::string> default_measures() const override { return {"test_beacon_counts"}; }
  void init(const swarm::ControllerContext& context) override {
    context_ = context;
    speed_ = context.params.at("speed_mps").get<double>();
    turn_every_ = context.params.at("turn_every").get<int>();
    reset();
  }
  swarm::ActuatorCommand step(const swarm::SensorFrame& frame) override {
    const bool turning = (step_ / turn_every_) % 2 == 1;
    telemetry_.state = turning ? 1 : 0;
    telemetry_.numbers = {static_cast<double>(frame.messages.size())};
    telemetry_.lists.assign(1, {});
    for (const auto& m : frame.messages) {
      if (telemetry_.lists[0].size() < 8) telemetry_.lists[0].push_back(static_cast<int>(m.sender));
    }
    swarm::ActuatorCommand c;
    c.left_mps = speed_;
    c.right_mps = turning ? -speed_ : speed_;
    c.broadcast = true;
    c.message = {static_cast<std::uint8_t>(context_.robot_id & 0xff),
                 static_cast<std::uint8_t>(context_.robot_id >> 8)};
    ++step_;
    return c;
  }
  void reset() override {
    step_ = 0;
    telemetry_ = swarm::Telemetry::shaped(telemetry_spec());
  }
  void telemetry_into(swarm::Telemetry& out) const override { out = telemetry_; }

 private:
  swarm::ControllerContext context_;
  double speed_ = 0.2;
  int turn_every_ = 20;
  std::uint64_t step_ = 0;
  swarm::Telemetry telemetry_;
};

/// Column beacon_heard (messages heard per second, from telemetry); summary beacon_heard_total
/// and beacon_turning_final; its own file beacon.csv (one line per observation with anyone
/// heard: tick, robot, first sender).
class BeaconMeasure : public swarm::Measure {
 public:
  std::vector<std::string> required_numbers() const override { return {"heard"}; }
  void start(const swarm::MeasureContext& context) override {
    heard_at_ = context.telemetry.number_index("heard");
    senders_at_ = context.telemetry.list_index("senders");
    if (!context.out_dir.empty()) {
      file_.open(context.out_dir + "/beacon.csv");
      file_ << "tick,robot,first_sender\n";
    }
  }
  std::vector<std::string> columns() const override { return {"beacon_heard"}; }
  void observe(const swarm::Observation& o) override {
    turning_ = 0;
    for (std::size_t r = 0; r < o.telemetry.size(); ++r) {
      const swarm::Telemetry& t = o.telemetry[r];
      if (t.numbers.size() <= static_cast<std::size_t>(heard_at_)) continue;
      const auto heard = static_cast<std::uint64_t>(t.numbers[static_cast<std::size_t>(heard_at_)]);
      second_ += heard;
      total_ += heard;
      turning_ += t.state == 1;
      const auto& senders = t.lists[static_cast<std::size_t>(senders_at_)];
      if (file_.is_open() && !senders.empty()) {
        file_ << o.sensed_tick << ',' << r << ',' << senders.front() << '\n';
      }
    }
  }
  void append_row(std::string& row) override {
    swarm::append_count(row, second_);
    second_ = 0;
  }
  void summarize(nlohmann::json& s) const override {
    s["beacon_heard_total"] = total_;
    s["beacon_turning_final"] = turning_;
  }
  void finish() override { file_.close(); }

 private:
  int heard_at_ = 0;
  int senders_at_ = 0;
  std::ofstream file_;
  std::uint64_t second_ = 0, total_ = 0, turning_ = 0;
};

/// True once both are registered (in every process that includes this header).
inline const bool kBeaconRegistered =
    swarm::register_controller("test_beacon",
                               [] { return std::make_unique<BeaconController>(); }) &&
    swarm::register_measure("test_beacon_counts", [] { return std::make_unique<BeaconMeasure>(); });

}  // namespace swarm_test
