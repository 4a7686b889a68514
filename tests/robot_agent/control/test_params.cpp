// ParamValues: a controller's parameters read through their declarations.

#include <catch2/catch.hpp>
#include <stdexcept>

#include "swarm/control/params.h"

using swarm::ParamValues;

namespace {

std::vector<swarm::ParamSpec> declared() {
  return {swarm::number_param("p", 0.5, 0.0, 1.0, "", "a probability"),
          swarm::integer_param("n", 3, 1, 10, "steps", "a count"),
          swarm::flag_param("on", true, "a flag"),
          swarm::choice_param("mode", "b", {"a", "b", "c"}, "a choice")};
}

enum class Mode { kA, kB, kC };

}  // namespace

TEST_CASE("parameter values take the declared defaults and the given values over them", "[params]") {
  const ParamValues v("ctl", declared(), nlohmann::json{{"p", 0.25}, {"mode", "c"}});
  CHECK(v.number("p") == 0.25);
  CHECK(v.integer("n") == 3);
  CHECK(v.flag("on"));
  CHECK(v.choice<Mode>("mode") == Mode::kC);
  CHECK(ParamValues("ctl", declared(), nlohmann::json()).choice<Mode>("mode") == Mode::kB);
  CHECK(v.all().at("n") == 3);
}

TEST_CASE("a parameter value outside its declaration is refused, naming controller and key",
          "[params]") {
  const auto refused = [](const nlohmann::json& given, const std::string& key) {
    const ParamValues v("ctl", declared(), given);
    try {
      if (key == "mode") {
        v.choice_index(key);
      } else {
        v.number(key);
      }
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(refused({{"p", 1.5}}, "p") == "ctl: p must be in [0, 1]");
  CHECK(refused({{"n", 0}}, "n") == "ctl: n must be in [1, 10]");
  CHECK(refused({{"mode", "d"}}, "mode") == "ctl: mode must be one of a, b, c");
  CHECK(refused({{"p", "half"}}, "p") == "ctl: p has the wrong type");
  CHECK(refused({{"p", 1.0}}, "p").empty());
}

TEST_CASE("reading an undeclared parameter is a programming error", "[params]") {
  const ParamValues v("ctl", declared(), nlohmann::json::object());
  CHECK_THROWS_AS(v.number("q"), std::logic_error);
  CHECK_THROWS_AS(v.choice_index("p"), std::logic_error);
}
