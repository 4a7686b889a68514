// The measure registry and the general measures: motion, messages, items.

#include "swarm/run/measure.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "swarm/robot/registry.h"
#include "swarm/scenario/scenario.h"

namespace swarm {
namespace {

/// mean_speed_mps (per second), distance_total_m; summary distance_total_m.
class MotionMeasure : public Measure {
 public:
  void start(const MeasureContext& context) override { dt_s_ = context.scenario.dt_s; }
  std::vector<std::string> columns() const override {
    return {"mean_speed_mps", "distance_total_m"};
  }
  void observe(const Observation& o) override {
    const std::vector<Pose>& poses = o.poses;
    if (last_.size() == poses.size() && !poses.empty()) {
      double sum = 0.0;
      for (std::size_t i = 0; i < poses.size(); ++i) {
        sum += std::hypot(poses[i].x_m - last_[i].x_m, poses[i].y_m - last_[i].y_m);
      }
      distance_total_m_ += sum;
      speed_sum_ += sum / (dt_s_ * static_cast<double>(poses.size()));
      ++ticks_;
    }
    last_ = poses;
  }
  void append_row(std::string& row) override {
    append_value(row, ",%.6f", ticks_ ? speed_sum_ / static_cast<double>(ticks_) : 0.0);
    append_value(row, ",%.4f", distance_total_m_);
    speed_sum_ = 0.0;
    ticks_ = 0;
  }
  void summarize(nlohmann::json& s) const override { s["distance_total_m"] = distance_total_m_; }

 private:
  double dt_s_ = 0.1;
  std::vector<Pose> last_;
  double distance_total_m_ = 0.0;
  double speed_sum_ = 0.0;  // over the current second
  std::uint64_t ticks_ = 0;
};

/// messages_* per second and in all.
class MessagesMeasure : public Measure {
 public:
  void start(const MeasureContext&) override {}
  std::vector<std::string> columns() const override {
    return {"messages_sent",     "messages_delivered", "messages_occluded",
            "messages_collided", "messages_dropped",   "messages_rejected"};
  }
  void observe(const Observation& o) override {
    add(total_, o.comm);
    add(second_, o.comm);
  }
  void append_row(std::string& row) override {
    for (std::uint64_t v : values(second_)) append_count(row, v);
    second_ = CommStats{};
  }
  void summarize(nlohmann::json& s) const override {
    const auto names = columns();
    const auto v = values(total_);
    for (std::size_t i = 0; i < names.size(); ++i) s[names[i]] = v[i];
  }

 private:
  static void add(CommStats& a, const CommStats& b) {
    a.sent += b.sent;
    a.rejected_oversize += b.rejected_oversize;
    a.delivered += b.delivered;
    a.occluded += b.occluded;
    a.collided += b.collided;
    a.dropped += b.dropped;
  }
  static std::vector<std::uint64_t> values(const CommStats& c) {
    return {c.sent, c.delivered, c.occluded, c.collided, c.dropped, c.rejected_oversize};
  }
  CommStats total_, second_;
};

/// items_on_ground, items_carried, items_retrieved (and per item source); summary
/// items_retrieved and items_grabbed per source.
class ItemsMeasure : public Measure {
 public:
  void start(const MeasureContext& context) override {
    sources_ = context.scenario.sources.size();
    for (const SourceConfig& s : context.scenario.sources) has_items_ |= s.type == "items";
  }
  std::vector<std::string> columns() const override {
    std::vector<std::string> c = {"items_on_ground", "items_carried", "items_retrieved"};
    if (has_items_) {
      for (std::size_t i = 0; i < sources_; ++i) {
        c.push_back("items_retrieved_source_" + std::to_string(i));
      }
    }
    return c;
  }
  void observe(const Observation& o) override {
    on_ground_ = carried_ = 0;
    for (const Item& it : o.items) (it.carried ? carried_ : on_ground_)++;
    stats_ = o.item_stats;
  }
  void append_row(std::string& row) override {
    std::uint64_t retrieved = 0;
    for (auto r : stats_.retrieved) retrieved += r;
    append_count(row, on_ground_);
    append_count(row, carried_);
    append_count(row, retrieved);
    if (has_items_) {
      for (std::size_t i = 0; i < sources_; ++i) {
        append_count(row, i < stats_.retrieved.size() ? stats_.retrieved[i] : 0);
      }
    }
  }
  void summarize(nlohmann::json& s) const override {
    s["items_retrieved"] = stats_.retrieved;
    s["items_grabbed"] = stats_.grabbed;
  }

 private:
  std::size_t sources_ = 0;
  bool has_items_ = false;
  std::uint64_t on_ground_ = 0, carried_ = 0;
  ItemStats stats_;
};

using Measures = Registry<Measure>;

// The general measures: every run has them, none can be registered under their names.
const Measures::Table& general_table() {
  static const Measures::Table table = {{"motion", Measures::factory<MotionMeasure>()},
                                        {"messages", Measures::factory<MessagesMeasure>()},
                                        {"items", Measures::factory<ItemsMeasure>()}};
  return table;
}

Measures& registry() {
  static Measures r(built_in_study_measures());
  return r;
}

}  // namespace

const std::vector<std::string>& general_measures() {
  static const std::vector<std::string> names = {"motion", "messages", "items"};
  return names;
}

std::unique_ptr<Measure> make_measure(const std::string& name) {
  const auto it = general_table().find(name);
  return it != general_table().end() ? it->second() : registry().make(name);
}

std::vector<std::string> measure_names() { return registry().names(); }

MeasureCatalog measure_catalog() {
  return {measure_names(), [](const std::string& name) {
            const auto measure = make_measure(name);
            return measure ? measure->required_numbers() : std::vector<std::string>{};
          }};
}

bool register_measure(const std::string& name, MeasureFactory factory) {
  if (general_table().count(name)) return false;
  return registry().add(name, std::move(factory));
}

void append_value(std::string& row, const char* format, double v) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, format, v);
  if (n > 0) row.append(buf, static_cast<std::size_t>(std::min<int>(n, sizeof buf - 1)));
}

void append_count(std::string& row, std::uint64_t v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, ",%llu", static_cast<unsigned long long>(v));
  if (n > 0) row.append(buf, static_cast<std::size_t>(n));
}

}  // namespace swarm
