#include "swarm/world/run_output.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <stdexcept>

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

RunRecorder::RunRecorder(const Scenario& scenario, std::string out_dir, bool record)
    : scenario_(scenario), out_dir_(std::move(out_dir)), record_(record) {
  per_second_ = std::max<Tick>(1, static_cast<Tick>(std::llround(1.0 / scenario.dt_s)));
  if (out_dir_.empty()) return;
  make_run_dir(out_dir_);
  {
    std::ofstream f = open_out(out_dir_ + "/scenario.resolved.yaml");
    f << "# Scenario as resolved by swarmsim: every default explicit.\n" << to_yaml(scenario_);
  }
  timeseries_ = open_out(out_dir_ + "/timeseries.csv");
  timeseries_ << "time_s,tick,mean_speed_mps,distance_total_m,messages_sent,messages_delivered,"
                 "messages_occluded,messages_collided,messages_dropped,messages_rejected,"
                 "items_on_ground,items_carried,items_retrieved\n";
  if (record_) {
    recording_ = open_out(out_dir_ + "/recording.csv");
    recording_ << "tick,time_s,robot,x_m,y_m,theta_rad,state,carrying\n";
  }
}

void RunRecorder::observe(const World& world, const CommStats& comm,
                          const std::vector<Telemetry>& telemetry) {
  const std::vector<Pose>& poses = world.poses();
  hash_.add(poses);
  if (!last_poses_.empty()) {
    double sum = 0.0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      sum += std::hypot(poses[i].x_m - last_poses_[i].x_m, poses[i].y_m - last_poses_[i].y_m);
    }
    distance_total_m_ += sum;
    speed_sum_second_ += sum / (scenario_.dt_s * static_cast<double>(poses.size()));
    ++ticks_in_second_;
  }
  last_poses_ = poses;
  auto add = [](CommStats& a, const CommStats& b) {
    a.sent += b.sent;
    a.rejected_oversize += b.rejected_oversize;
    a.delivered += b.delivered;
    a.occluded += b.occluded;
    a.collided += b.collided;
    a.dropped += b.dropped;
  };
  add(total_, comm);
  add(second_, comm);

  if (recording_.is_open()) {
    const Tick t = world.tick();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "%llu,%.1f,%zu,%.6f,%.6f,%.6f,",
                    static_cast<unsigned long long>(t), static_cast<double>(t) * scenario_.dt_s, i,
                    poses[i].x_m, poses[i].y_m, poses[i].theta_rad);
      recording_ << line << (i < telemetry.size() ? telemetry[i].state : "") << ','
                 << (world.carried_item(static_cast<RobotId>(i)) >= 0 ? 1 : 0) << '\n';
    }
  }
  if (world.tick() % per_second_ == 0) write_row(world);
  ++ticks_seen_;
}

void RunRecorder::write_row(const World& world) {
  std::uint64_t on_ground = 0, carried = 0, retrieved = 0;
  for (const Item& it : world.items()) (it.carried ? carried : on_ground)++;
  for (auto r : world.item_stats().retrieved) retrieved += r;
  const double mean_speed = ticks_in_second_ ? speed_sum_second_ / ticks_in_second_ : 0.0;
  if (timeseries_.is_open()) {
    char line[256];
    std::snprintf(line, sizeof line, "%.1f,%llu,%.6f,%.4f,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%llu\n",
                  static_cast<double>(world.tick()) * scenario_.dt_s,
                  static_cast<unsigned long long>(world.tick()), mean_speed, distance_total_m_,
                  static_cast<unsigned long long>(second_.sent),
                  static_cast<unsigned long long>(second_.delivered),
                  static_cast<unsigned long long>(second_.occluded),
                  static_cast<unsigned long long>(second_.collided),
                  static_cast<unsigned long long>(second_.dropped),
                  static_cast<unsigned long long>(second_.rejected_oversize),
                  static_cast<unsigned long long>(on_ground),
                  static_cast<unsigned long long>(carried),
                  static_cast<unsigned long long>(retrieved));
    timeseries_ << line;
  }
  second_ = CommStats{};
  speed_sum_second_ = 0.0;
  ticks_in_second_ = 0;
}

nlohmann::json RunRecorder::finish(double wall_time_s, const nlohmann::json& extra) {
  const Tick ticks = ticks_seen_ > 0 ? ticks_seen_ - 1 : 0;  // observations include tick 0
  const double robots = static_cast<double>(scenario_.robots.count);
  nlohmann::json s;
  s["seed"] = scenario_.seed;
  s["ticks"] = ticks;
  s["robots"] = scenario_.robots.count;
  s["controller"] = scenario_.controller.name;
  s["sim_time_s"] = static_cast<double>(ticks) * scenario_.dt_s;
  s["wall_time_s"] = wall_time_s;
  s["robot_steps_per_s"] = wall_time_s > 0 ? static_cast<double>(ticks) * robots / wall_time_s : 0.0;
  s["real_time_factor"] =
      wall_time_s > 0 ? static_cast<double>(ticks) * scenario_.dt_s / wall_time_s : 0.0;
  s["trajectory_hash"] = hash_.hex();
  s["distance_total_m"] = distance_total_m_;
  s["messages_sent"] = total_.sent;
  s["messages_delivered"] = total_.delivered;
  s["messages_occluded"] = total_.occluded;
  s["messages_collided"] = total_.collided;
  s["messages_dropped"] = total_.dropped;
  s["messages_rejected"] = total_.rejected_oversize;
  for (auto& [k, v] : extra.items()) s[k] = v;
  if (!out_dir_.empty()) {
    timeseries_.close();
    recording_.close();
    std::ofstream f = open_out(out_dir_ + "/summary.json");
    f << s.dump(2) << "\n";
  }
  return s;
}

}  // namespace swarm
