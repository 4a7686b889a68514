#include "swarm/world/run_output.h"

#include <algorithm>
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

/// Appends `v` to `row` as text with printf format `format`.
template <typename T>
void append(std::string& row, const char* format, T v) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, format, v);
  if (n > 0) row.append(buf, static_cast<std::size_t>(std::min<int>(n, sizeof buf - 1)));
}

}  // namespace

Vec2 odometric_to_world(const Vec2& p, const Pose& odo, const Pose& truth) {
  const double a = truth.theta_rad - odo.theta_rad;
  const double c = std::cos(a), s = std::sin(a);
  const double dx = p.x() - odo.x_m, dy = p.y() - odo.y_m;
  return Vec2(truth.x_m + c * dx - s * dy, truth.y_m + s * dx + c * dy);
}

const AreaEstimate* known_estimate(const Telemetry& telemetry, const char* area) {
  for (const AreaEstimate& e : telemetry.estimates) {
    if (e.confidence != 0.0 && e.area == area) return &e;
  }
  return nullptr;
}

int committed_source(const Telemetry& telemetry, const Pose& true_pose,
                     const std::vector<SourceConfig>& sources) {
  if (!telemetry.has_odometry || sources.empty()) return -1;
  const AreaEstimate* source = known_estimate(telemetry, "source");
  if (!source || !known_estimate(telemetry, "nest")) return -1;
  const Vec2 p =
      odometric_to_world(Vec2(source->x_m, source->y_m), telemetry.odometry_pose, true_pose);
  int best = 0;
  double best_d2 = (sources[0].center - p).squaredNorm();
  for (std::size_t i = 1; i < sources.size(); ++i) {
    const double d2 = (sources[i].center - p).squaredNorm();
    if (d2 < best_d2) {
      best = static_cast<int>(i);
      best_d2 = d2;
    }
  }
  return best;
}

double nest_error(const Telemetry& telemetry, const Pose& true_pose, const Vec2& nest) {
  if (!telemetry.has_odometry) return -1.0;
  const AreaEstimate* e = known_estimate(telemetry, "nest");
  if (!e) return -1.0;
  return (odometric_to_world(Vec2(e->x_m, e->y_m), telemetry.odometry_pose, true_pose) - nest)
      .norm();
}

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
  committed_counts_.assign(scenario.sources.size(), 0);
  items_retrieved_.assign(scenario.sources.size(), 0);
  if (out_dir_.empty()) return;
  make_run_dir(out_dir_);
  {
    std::ofstream f = open_out(out_dir_ + "/scenario.resolved.yaml");
    f << "# Scenario as resolved by swarmsim: every default explicit.\n" << to_yaml(scenario_);
  }
  timeseries_ = open_out(out_dir_ + "/timeseries.csv");
  timeseries_ << "time_s,tick,mean_speed_mps,distance_total_m,messages_sent,messages_delivered,"
                 "messages_occluded,messages_collided,messages_dropped,messages_rejected,"
                 "items_on_ground,items_carried,items_retrieved";
  const std::size_t ns = scenario_.sources.size();
  for (std::size_t i = 0; i < ns; ++i) timeseries_ << ",committed_source_" << i;
  timeseries_ << ",uncommitted,round_trips_total";
  for (std::size_t i = 0; i < ns; ++i) timeseries_ << ",items_retrieved_source_" << i;
  timeseries_ << ",nest_error_mean_m\n";
  switches_file_ = open_out(out_dir_ + "/switches.csv");
  switches_file_ << "time_s,robot,x_m,y_m,from_source,to_source\n";
  if (record_) {
    recording_ = open_out(out_dir_ + "/recording.csv");
    recording_ << "tick,time_s,robot,x_m,y_m,theta_rad,state,carrying\n";
    recording_items_ = open_out(out_dir_ + "/recording_items.csv");
    recording_items_ << "tick,item,source,x_m,y_m,carried\n";
  }
}

void RunRecorder::measure(const World& world, const std::vector<Pose>& matched,
                          const std::vector<Telemetry>& telemetry, Tick matched_tick) {
  const std::size_t n = matched.size();
  const std::vector<SourceConfig>& sources = scenario_.sources;
  if (committed_.size() != n) {
    committed_.assign(n, -1);
    last_source_.assign(n, -1);
  }
  committed_counts_.assign(sources.size(), 0);
  uncommitted_ = 0;
  round_trips_ = 0;
  nest_error_sum_m_ = 0.0;
  nest_error_robots_ = 0;
  const Vec2 nest = scenario_.nest.center;
  for (std::size_t r = 0; r < n; ++r) {
    if (r >= telemetry.size()) {
      committed_[r] = -1;
      ++uncommitted_;
      continue;
    }
    const Telemetry& t = telemetry[r];
    round_trips_ += t.round_trips;
    if (t.estimates.empty()) {  // e.g. random_walk: nothing to map
      committed_[r] = -1;
      ++uncommitted_;
      continue;
    }
    const int c = committed_source(t, matched[r], sources);
    committed_[r] = c;
    if (c < 0) {
      ++uncommitted_;
    } else {
      ++committed_counts_[static_cast<std::size_t>(c)];
      if (last_source_[r] >= 0 && last_source_[r] != c) {
        ++switches_;
        if (switches_file_.is_open()) {
          char line[160];
          std::snprintf(line, sizeof line, "%.1f,%zu,%.6f,%.6f,%d,%d\n",
                        static_cast<double>(matched_tick) * scenario_.dt_s, r, matched[r].x_m,
                        matched[r].y_m, last_source_[r], c);
          switches_file_ << line;
        }
      }
      last_source_[r] = c;
    }
    const double e = nest_error(t, matched[r], nest);
    if (e >= 0.0) {
      nest_error_sum_m_ += e;
      ++nest_error_robots_;
    }
  }
  items_retrieved_ = world.item_stats().retrieved;
}

void RunRecorder::observe(const World& world, const CommStats& comm,
                          const std::vector<Telemetry>& telemetry) {
  const std::vector<Pose>& poses = world.poses();
  hash_.add(poses);
  // Telemetry of the last control step goes with the poses that step sensed.
  const bool previous = last_poses_.size() == poses.size();
  measure(world, previous ? last_poses_ : poses, telemetry,
          previous && world.tick() > 0 ? world.tick() - 1 : world.tick());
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
    std::snprintf(
        line, sizeof line, "%.1f,%llu,%.6f,%.4f,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%llu,%llu",
        static_cast<double>(world.tick()) * scenario_.dt_s,
        static_cast<unsigned long long>(world.tick()), mean_speed, distance_total_m_,
        static_cast<unsigned long long>(second_.sent),
        static_cast<unsigned long long>(second_.delivered),
        static_cast<unsigned long long>(second_.occluded),
        static_cast<unsigned long long>(second_.collided),
        static_cast<unsigned long long>(second_.dropped),
        static_cast<unsigned long long>(second_.rejected_oversize),
        static_cast<unsigned long long>(on_ground), static_cast<unsigned long long>(carried),
        static_cast<unsigned long long>(retrieved));
    row_.assign(line);
    for (std::uint64_t c : committed_counts_)
      append(row_, ",%llu", static_cast<unsigned long long>(c));
    append(row_, ",%llu", static_cast<unsigned long long>(uncommitted_));
    append(row_, ",%llu", static_cast<unsigned long long>(round_trips_));
    for (std::uint64_t c : items_retrieved_)
      append(row_, ",%llu", static_cast<unsigned long long>(c));
    append(row_, ",%.6f", nest_error_robots_ ? nest_error_sum_m_ / nest_error_robots_ : 0.0);
    row_ += '\n';
    timeseries_ << row_;
  }
  second_ = CommStats{};
  speed_sum_second_ = 0.0;
  ticks_in_second_ = 0;
}

nlohmann::json RunRecorder::finish(double wall_time_s, const World& world,
                                   const std::vector<Telemetry>& telemetry,
                                   const RunFaults& faults, const nlohmann::json& extra) {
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
  s["committed_final"] = committed_counts_;
  s["uncommitted_final"] = uncommitted_;
  s["round_trips"] = round_trips_;
  s["items_retrieved"] = items_retrieved_;
  s["nest_error_mean_m"] =
      nest_error_robots_ ? nest_error_sum_m_ / static_cast<double>(nest_error_robots_) : 0.0;
  s["nest_error_robots"] = nest_error_robots_;
  s["switches"] = switches_;
  s["items_grabbed"] = world.item_stats().grabbed;
  std::map<std::string, int> states;
  for (const Telemetry& t : telemetry) ++states[t.state];
  s["states_final"] = states;
  s["rejected_samples"] = faults.rejected_samples;
  s["robots_lost"] = faults.robots_lost;
  s["missed_commands"] = faults.missed_commands;
  s["ticks_without_deliveries"] = faults.ticks_without_deliveries;
  for (auto& [k, v] : extra.items()) s[k] = v;
  if (!out_dir_.empty()) {
    timeseries_.close();
    recording_.close();
    recording_items_.close();
    switches_file_.close();
    std::ofstream f = open_out(out_dir_ + "/summary.json");
    f << s.dump(2) << "\n";
  }
  return s;
}

}  // namespace swarm
