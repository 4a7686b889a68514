// Parameter declarations of controllers: ranges, choices, defaults.

#include <cmath>
#include <cstdio>

#include "swarm/control/controller.h"

namespace swarm {
namespace {

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

std::string ParamSpec::allowed() const {
  if (default_value.is_string()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    return choices.empty() ? "" : "one of " + list;
  }
  if (!default_value.is_number()) return "";
  const bool lo = min > -1e299, hi = max < 1e299;
  if (!lo && !hi) return "";
  return std::string("[") + (lo ? number_text(min) : "-inf") + ", " +
         (hi ? number_text(max) : "inf") + (max_exclusive ? ")" : "]");
}

std::string ParamSpec::problem(const nlohmann::json& value) const {
  if (value.is_number()) {
    const double v = value.get<double>();
    if (!std::isfinite(v) || v < min || v > max || (max_exclusive && v >= max)) {
      return "must be in " + allowed();
    }
  } else if (value.is_string() && !choices.empty()) {
    for (const auto& c : choices) {
      if (c == value.get<std::string>()) return "";
    }
    return "must be " + allowed();
  }
  return "";
}

ParamSpec number_param(std::string name, double default_value, double min, double max,
                       std::string unit, std::string meaning, bool max_exclusive) {
  ParamSpec p;
  p.name = std::move(name);
  p.default_value = default_value;
  p.min = min;
  p.max = max;
  p.max_exclusive = max_exclusive;
  p.unit = std::move(unit);
  p.meaning = std::move(meaning);
  return p;
}

ParamSpec integer_param(std::string name, int default_value, int min, int max, std::string unit,
                        std::string meaning) {
  ParamSpec p = number_param(std::move(name), 0, min, max, std::move(unit), std::move(meaning));
  p.default_value = default_value;
  return p;
}

ParamSpec flag_param(std::string name, bool default_value, std::string meaning) {
  ParamSpec p;
  p.name = std::move(name);
  p.default_value = default_value;
  p.meaning = std::move(meaning);
  return p;
}

ParamSpec choice_param(std::string name, std::string default_value,
                       std::vector<std::string> choices, std::string meaning) {
  ParamSpec p;
  p.name = std::move(name);
  p.default_value = std::move(default_value);
  p.choices = std::move(choices);
  p.meaning = std::move(meaning);
  return p;
}

nlohmann::json default_params(const std::vector<ParamSpec>& params) {
  nlohmann::json j = nlohmann::json::object();
  for (const ParamSpec& p : params) j[p.name] = p.default_value;
  return j;
}

}  // namespace swarm
