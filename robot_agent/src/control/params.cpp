// Parameter declarations of controllers: ranges, choices, defaults.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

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

ParamValues::ParamValues(std::string who, std::vector<ParamSpec> declared,
                         const nlohmann::json& given)
    : who_(std::move(who)), declared_(std::move(declared)), values_(default_params(declared_)) {
  if (given.is_object()) values_.update(given);
}

const nlohmann::json& ParamValues::checked(const std::string& key) const {
  const auto spec = std::find_if(declared_.begin(), declared_.end(),
                                 [&](const ParamSpec& p) { return p.name == key; });
  if (spec == declared_.end()) throw std::logic_error(who_ + ": " + key + " is not declared");
  const nlohmann::json& value = values_.at(key);
  const bool same_type =
      value.is_number() ? spec->default_value.is_number() : value.type() == spec->default_value.type();
  const std::string problem = same_type ? spec->problem(value) : "has the wrong type";
  if (!problem.empty()) throw std::invalid_argument(who_ + ": " + key + " " + problem);
  return value;
}

double ParamValues::number(const std::string& key) const { return checked(key).get<double>(); }

int ParamValues::integer(const std::string& key) const { return checked(key).get<int>(); }

bool ParamValues::flag(const std::string& key) const { return checked(key).get<bool>(); }

std::size_t ParamValues::choice_index(const std::string& key) const {
  const auto spec = std::find_if(declared_.begin(), declared_.end(),
                                 [&](const ParamSpec& p) { return p.name == key; });
  if (spec == declared_.end() || spec->choices.empty()) {
    throw std::logic_error(who_ + ": " + key + " is not a declared choice");
  }
  const std::string value = checked(key).get<std::string>();
  return static_cast<std::size_t>(std::find(spec->choices.begin(), spec->choices.end(), value) -
                                  spec->choices.begin());
}

}  // namespace swarm
