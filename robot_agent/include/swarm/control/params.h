#pragma once
// Parameter declarations: each controller parameter's name, default, range or choices, unit and
// meaning. The scenario loader checks `controller.params` against them; `swarm check
// --list-params` prints them.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace swarm {

/// One parameter a controller reads from `controller.params`.
struct ParamSpec {
  std::string name;                   ///< key under controller.params
  nlohmann::json default_value;       ///< its JSON type is the parameter's type
  double min = -1e300;                ///< numbers: smallest allowed value
  double max = 1e300;                 ///< numbers: largest allowed value
  bool max_exclusive = false;         ///< numbers: max itself is not allowed
  std::vector<std::string> choices;   ///< strings: the allowed values (empty: any)
  std::string unit;                   ///< e.g. "m", "m/s", "steps", "" (none)
  std::string meaning;                ///< one line

  /// Empty when `value` (of the default's JSON type) is allowed, else why not.
  std::string problem(const nlohmann::json& value) const;
  /// "[0, 1)" or "one of fermi, hs" or "" (any value of its type).
  std::string allowed() const;
};

/// A number parameter in [min, max] (or [min, max) when `max_exclusive`).
ParamSpec number_param(std::string name, double default_value, double min, double max,
                       std::string unit, std::string meaning, bool max_exclusive = false);
/// An integer parameter in [min, max].
ParamSpec integer_param(std::string name, int default_value, int min, int max, std::string unit,
                        std::string meaning);
/// A true/false parameter.
ParamSpec flag_param(std::string name, bool default_value, std::string meaning);
/// A string parameter, one of `choices`.
ParamSpec choice_param(std::string name, std::string default_value,
                       std::vector<std::string> choices, std::string meaning);
/// Every parameter's default, as the `controller.params` object.
nlohmann::json default_params(const std::vector<ParamSpec>& params);

/// A controller's `controller.params` with every declared default merged in, read through the
/// declarations: each read checks the value against its ParamSpec (type, range, choices) and
/// throws std::invalid_argument "<who>: <key> <problem>" otherwise. The scenario loader has
/// already refused such values; this guards controllers made without a scenario.
class ParamValues {
 public:
  ParamValues(std::string who, std::vector<ParamSpec> declared, const nlohmann::json& given);
  /// A number parameter's value.
  double number(const std::string& key) const;
  /// An integer parameter's value.
  int integer(const std::string& key) const;
  /// A flag's value.
  bool flag(const std::string& key) const;
  /// A choice parameter's value as the index of its declared choice.
  std::size_t choice_index(const std::string& key) const;
  /// A choice parameter's value as an enumeration whose values follow the declared choices'
  /// order (the declaration is the one list of the names).
  template <typename Enum>
  Enum choice(const std::string& key) const {
    return static_cast<Enum>(choice_index(key));
  }
  /// Every value, defaults merged.
  const nlohmann::json& all() const { return values_; }

 private:
  const nlohmann::json& checked(const std::string& key) const;

  std::string who_;
  std::vector<ParamSpec> declared_;
  nlohmann::json values_;
};

}  // namespace swarm
