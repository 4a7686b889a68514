#include "swarm/run/run_recorder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <stdexcept>

#include "swarm/control/controller.h"
#include "swarm/robot/random.h"

namespace swarm {
namespace {

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

std::ofstream open_out(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
  return f;
}


}  // namespace

void TrajectoryHash::add(const std::vector<Pose>& poses) {
  for (const Pose& p : poses) {
    h_ = mix64(h_ ^ bits(p.x_m));
    h_ = mix64(h_ ^ bits(p.y_m));
    h_ = mix64(h_ ^ bits(p.theta_rad));
  }
}

std::string TrajectoryHash::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
  return buf;
}

void make_run_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create run directory " + dir + ": " + ec.message());
}

RunRecorder::RunRecorder(const Scenario& scenario, std::string out_dir, RecordOptions record)
    : scenario_(scenario), out_dir_(std::move(out_dir)) {
  per_second_ = std::max<Tick>(1, static_cast<Tick>(std::llround(1.0 / scenario.dt_s)));
  if (auto controller = make_controller(scenario.controller.name)) {
    telemetry_spec_ = controller->telemetry_spec();
  }
  measure_names_ = general_measures();
  for (const auto& name : scenario.measures) measure_names_.push_back(name);
  if (!out_dir_.empty()) make_run_dir(out_dir_);
  const MeasureContext context{scenario_, telemetry_spec_, out_dir_};
  for (const auto& name : measure_names_) {
    auto measure = make_measure(name);
    if (!measure) throw std::runtime_error("unknown measure " + name);
    measure->start(context);
    measures_.push_back(std::move(measure));
  }
  if (out_dir_.empty()) return;
  {
    std::ofstream f = open_out(out_dir_ + "/scenario.resolved.yaml");
    f << "# Scenario as resolved by swarmsim: every default explicit.\n" << to_yaml(scenario_);
  }
  timeseries_ = open_out(out_dir_ + "/timeseries.csv");
  timeseries_ << "time_s,tick";
  for (const auto& m : measures_) {
    for (const auto& c : m->columns()) timeseries_ << ',' << c;
  }
  timeseries_ << '\n';
  if (record.mcap) {
    RecordingInfo info;
    info.scenario_yaml = to_yaml(scenario_);
    info.seed = scenario_.seed;
    info.dt_s = scenario_.dt_s;
    info.robots = static_cast<std::size_t>(scenario_.robots.count);
    info.controller = scenario_.controller.name;
    info.telemetry = telemetry_spec_;
    for (const auto& m : measures_) {
      for (const auto& c : m->columns()) info.metric_columns.push_back(c);
    }
    mcap_ = std::make_unique<RecordingWriter>(out_dir_ + "/recording.mcap", info);
  }
  if (record.csv) {
    recording_ = open_out(out_dir_ + "/recording.csv");
    recording_ << "tick,time_s,robot,x_m,y_m,theta_rad,state,carrying\n";
    recording_items_ = open_out(out_dir_ + "/recording_items.csv");
    recording_items_ << "tick,item,source,x_m,y_m,carried\n";
    recording_messages_ = open_out(out_dir_ + "/recording_messages.csv");
    recording_messages_ << "tick,receiver,senders\n";
    if (!telemetry_spec_.numbers.empty()) {
      recording_telemetry_ = open_out(out_dir_ + "/recording_telemetry.csv");
      recording_telemetry_ << "tick,robot";
      for (const TelemetryValueSpec& v : telemetry_spec_.numbers) recording_telemetry_ << ',' << v.name;
      recording_telemetry_ << '\n';
    }
  }
}

RunRecorder::~RunRecorder() = default;

void RunRecorder::observe(const World& world, const CommStats& comm,
                          const std::vector<Telemetry>& telemetry, const Deliveries* deliveries) {
  const std::vector<Pose>& poses = world.poses();
  hash_.add(poses);
  // Telemetry of the last control step goes with the poses that step sensed.
  const bool previous = last_poses_.size() == poses.size();
  const Observation o{world.tick(),
                      poses,
                      previous ? last_poses_ : poses,
                      previous && world.tick() > 0 ? world.tick() - 1 : world.tick(),
                      telemetry,
                      world.items(),
                      world.item_stats(),
                      comm};
  for (const auto& m : measures_) m->observe(o);

  if (recording_.is_open()) {
    const Tick t = world.tick();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "%llu,%.1f,%zu,%.6f,%.6f,%.6f,",
                    static_cast<unsigned long long>(t), static_cast<double>(t) * scenario_.dt_s, i,
                    poses[i].x_m, poses[i].y_m, poses[i].theta_rad);
      recording_ << line << (i < telemetry.size() ? state_of(telemetry_spec_, telemetry[i]) : "")
                 << ',' << (world.carried_item(static_cast<RobotId>(i)) >= 0 ? 1 : 0) << '\n';
    }
  }
  if (recording_items_.is_open()) {
    const Tick t = world.tick();
    for (const Item& it : world.items()) {
      char line[160];
      std::snprintf(line, sizeof line, "%llu,%llu,%d,%.6f,%.6f,%d\n",
                    static_cast<unsigned long long>(t), static_cast<unsigned long long>(it.id),
                    it.source, it.position.x(), it.position.y(), it.carried ? 1 : 0);
      recording_items_ << line;
    }
  }
  if (recording_messages_.is_open() && deliveries) {
    const Tick t = world.tick();
    for (std::size_t r = 0; r < deliveries->inbox.size(); ++r) {
      if (deliveries->inbox[r].empty()) continue;
      recording_messages_ << t << ',' << r << ',';
      const char* sep = "";
      for (const ReceivedMessage& m : deliveries->inbox[r]) {
        recording_messages_ << sep << m.sender;
        sep = ";";
      }
      recording_messages_ << '\n';
    }
  }
  if (recording_telemetry_.is_open()) {
    const Tick t = world.tick();
    for (std::size_t r = 0; r < telemetry.size(); ++r) {
      recording_telemetry_ << t << ',' << r;
      for (std::size_t k = 0; k < telemetry_spec_.numbers.size(); ++k) {
        char cell[32];
        std::snprintf(cell, sizeof cell, ",%.6g",
                      k < telemetry[r].numbers.size() ? telemetry[r].numbers[k] : 0.0);
        recording_telemetry_ << cell;
      }
      recording_telemetry_ << '\n';
    }
  }
  if (mcap_) {
    const Tick t = world.tick();
    if (deliveries) mcap_->write_deliveries(t, *deliveries);
    carrying_.resize(poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
      carrying_[i] = world.carried_item(static_cast<RobotId>(i)) >= 0 ? 1 : 0;
    }
    mcap_->write_tick(t, poses, telemetry, carrying_, world.items());
  }
  last_poses_ = poses;
  if (world.tick() % per_second_ == 0) write_row(world.tick());
  ++ticks_seen_;
}

void RunRecorder::write_row(Tick tick) {
  char line[64];
  std::snprintf(line, sizeof line, "%.1f,%llu", static_cast<double>(tick) * scenario_.dt_s,
                static_cast<unsigned long long>(tick));
  row_.assign(line);
  for (const auto& m : measures_) m->append_row(row_);
  if (mcap_) {  // the measures' cells, after time_s and tick
    cells_.clear();
    std::string_view rest(row_);
    for (int skip = 0; skip < 2; ++skip) {
      const std::size_t comma = rest.find(',');
      rest.remove_prefix(comma == std::string_view::npos ? rest.size() : comma + 1);
    }
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      cells_.push_back(rest.substr(0, comma));
      rest.remove_prefix(comma == std::string_view::npos ? rest.size() : comma + 1);
    }
    mcap_->write_metrics(tick, cells_);
  }
  row_ += '\n';
  if (timeseries_.is_open()) timeseries_ << row_;
}

nlohmann::json RunRecorder::finish(double wall_time_s, const std::vector<Telemetry>& telemetry,
                                   const RunFaults& faults, const nlohmann::json& extra) {
  const Tick ticks = ticks_seen_ > 0 ? ticks_seen_ - 1 : 0;  // observations include tick 0
  const double robots = static_cast<double>(scenario_.robots.count);
  nlohmann::json s;
  s["seed"] = scenario_.seed;
  s["ticks"] = ticks;
  s["robots"] = scenario_.robots.count;
  s["controller"] = scenario_.controller.name;
  s["measures"] = measure_names_;
  s["sim_time_s"] = static_cast<double>(ticks) * scenario_.dt_s;
  s["wall_time_s"] = wall_time_s;
  s["robot_steps_per_s"] = wall_time_s > 0 ? static_cast<double>(ticks) * robots / wall_time_s : 0.0;
  s["real_time_factor"] =
      wall_time_s > 0 ? static_cast<double>(ticks) * scenario_.dt_s / wall_time_s : 0.0;
  s["trajectory_hash"] = hash_.hex();
  for (const auto& m : measures_) m->summarize(s);
  std::map<std::string, int> states;
  for (const Telemetry& t : telemetry) ++states[state_of(telemetry_spec_, t)];
  s["states_final"] = states;
  s["rejected_samples"] = faults.rejected_samples;
  s["robots_lost"] = faults.robots_lost;
  s["robots_rejoined"] = faults.robots_rejoined;
  s["missed_commands"] = faults.missed_commands;
  s["ticks_without_deliveries"] = faults.ticks_without_deliveries;
  for (auto& [k, v] : extra.items()) s[k] = v;
  for (const auto& m : measures_) m->finish();
  if (mcap_) mcap_->close();
  if (!out_dir_.empty()) {
    timeseries_.close();
    recording_.close();
    recording_items_.close();
    recording_messages_.close();
    recording_telemetry_.close();
    std::ofstream f = open_out(out_dir_ + "/summary.json");
    f << s.dump(2) << "\n";
  }
  return s;
}

}  // namespace swarm
