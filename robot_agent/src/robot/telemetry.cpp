#include "swarm/robot/telemetry.h"

#include <cmath>
#include <set>

namespace swarm {
namespace {

int index_of(const std::vector<TelemetryValueSpec>& values, const std::string& name) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (values[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

int TelemetrySpec::number_index(const std::string& name) const { return index_of(numbers, name); }
int TelemetrySpec::list_index(const std::string& name) const { return index_of(lists, name); }

std::string TelemetrySpec::problem() const {
  if (states.empty()) return "declares no state";
  if (states.size() > kMaxTelemetryStates) return "declares more than 64 states";
  if (numbers.size() > kMaxTelemetryNumbers) return "declares more than 32 numbers";
  if (lists.size() > kMaxTelemetryLists) return "declares more than 8 lists";
  std::set<std::string> names;
  for (const auto* group : {&numbers, &lists}) {
    for (const TelemetryValueSpec& v : *group) {
      if (v.name.empty() || !names.insert(v.name).second) return "value name '" + v.name + "' is empty or repeated";
      if (!(v.min <= v.max)) return "value '" + v.name + "' has min > max";
      if (group == &lists && (v.max_length == 0 || v.max_length > kMaxTelemetryListLength)) {
        return "list '" + v.name + "' must have a max_length in 1..64";
      }
    }
  }
  return "";
}

Telemetry Telemetry::shaped(const TelemetrySpec& spec) {
  Telemetry t;
  t.numbers.assign(spec.numbers.size(), 0.0);
  t.lists.assign(spec.lists.size(), {});
  return t;
}

const std::string& state_of(const TelemetrySpec& spec, const Telemetry& telemetry) {
  static const std::string unknown = "?";
  return telemetry.state < spec.states.size() ? spec.states[telemetry.state] : unknown;
}

std::string telemetry_problem(const Telemetry& t, const TelemetrySpec& spec) {
  if (t.state >= spec.states.size()) return "state index out of range";
  if (t.numbers.size() != spec.numbers.size()) return "wrong number of numbers";
  if (t.lists.size() != spec.lists.size()) return "wrong number of lists";
  for (std::size_t i = 0; i < t.numbers.size(); ++i) {
    const double v = t.numbers[i];
    if (!std::isfinite(v) || v < spec.numbers[i].min || v > spec.numbers[i].max) {
      return "number '" + spec.numbers[i].name + "' out of its bounds";
    }
  }
  for (std::size_t i = 0; i < t.lists.size(); ++i) {
    const TelemetryValueSpec& s = spec.lists[i];
    if (t.lists[i].size() > s.max_length) return "list '" + s.name + "' too long";
    for (std::int32_t v : t.lists[i]) {
      if (v < s.min || v > s.max) return "list '" + s.name + "' has an element out of bounds";
    }
  }
  return "";
}

}  // namespace swarm
