// What controllers declare: parameters with ranges, telemetry within the wire's bounds.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <iterator>

#include "support/files.h"
#include "swarm/control/controller.h"
#include "swarm/robot/telemetry.h"

using namespace swarm;

TEST_CASE("every registered controller declares allowed defaults and telemetry within the bounds",
          "[declarations]") {
  for (const std::string& name : controller_names()) {
    INFO(name);
    const auto c = make_controller(name);
    REQUIRE(c);
    for (const ParamSpec& p : c->parameters()) {
      INFO(p.name);
      CHECK(p.problem(p.default_value).empty());
      CHECK_FALSE(p.meaning.empty());
    }
    const TelemetrySpec spec = c->telemetry_spec();
    CHECK(spec.problem().empty());
    // Its telemetry after init has the declared shape.
    ControllerContext ctx;
    ctx.params = c->default_params();
    ctx.true_sources = {Vec2(3, 0)};
    c->init(ctx);
    CHECK(telemetry_problem(c->telemetry(), spec).empty());
  }
}

TEST_CASE("a parameter out of its range or not one of its choices is named with what is allowed",
          "[declarations]") {
  const ParamSpec rho = number_param("rho", 0.0, 0.0, 1.0, "", "concentration", true);
  CHECK(rho.problem(0.5).empty());
  CHECK(rho.problem(1.0) == "must be in [0, 1)");
  CHECK(rho.problem(-0.1) == "must be in [0, 1)");
  CHECK(rho.problem(std::nan("")) == "must be in [0, 1)");
  const ParamSpec tau = integer_param("tau_steps", 10, 1, 100, "steps", "period");
  CHECK(tau.problem(0) == "must be in [1, 100]");
  CHECK(tau.problem(100).empty());
  const ParamSpec mech = choice_param("aggregation", "wa", {"hs", "wa"}, "mechanism");
  CHECK(mech.problem("wa").empty());
  CHECK(mech.problem("avg") == "must be one of hs, wa");
  CHECK(default_params({rho, tau, mech}) == nlohmann::json{{"rho", 0.0}, {"tau_steps", 10},
                                                           {"aggregation", "wa"}});
}

TEST_CASE("telemetry that does not fit its declaration is told apart", "[declarations]") {
  TelemetrySpec spec;
  spec.states = {"a", "b"};
  spec.numbers = {{"count", 0, 10, 0, "", "a count"}};
  spec.lists = {{"words", 0, 99, 3, "", "word ids"}};
  REQUIRE(spec.problem().empty());
  Telemetry t = Telemetry::shaped(spec);
  CHECK(telemetry_problem(t, spec).empty());
  CHECK(state_of(spec, t) == "a");
  t.state = 2;
  CHECK_FALSE(telemetry_problem(t, spec).empty());
  CHECK(state_of(spec, t) == "?");
  t.state = 1;
  t.numbers[0] = 11;
  CHECK(telemetry_problem(t, spec) == "number 'count' out of its bounds");
  t.numbers[0] = std::nan("");
  CHECK(telemetry_problem(t, spec) == "number 'count' out of its bounds");
  t.numbers[0] = 3;
  t.lists[0] = {1, 2, 3, 4};
  CHECK(telemetry_problem(t, spec) == "list 'words' too long");
  t.lists[0] = {1, 100};
  CHECK(telemetry_problem(t, spec) == "list 'words' has an element out of bounds");
  t.lists.clear();
  CHECK(telemetry_problem(t, spec) == "wrong number of lists");
  // Declarations past the wire's bounds are refused.
  TelemetrySpec big;
  big.numbers.assign(kMaxTelemetryNumbers + 1, {"x", 0, 1, 0, "", ""});
  CHECK_FALSE(big.problem().empty());
  TelemetrySpec twice;
  twice.numbers = {{"x", 0, 1, 0, "", ""}, {"x", 0, 1, 0, "", ""}};
  CHECK_FALSE(twice.problem().empty());
}

TEST_CASE("docs/controllers.md lists every parameter of every registered controller",
          "[declarations][docs]") {
  const std::string doc = swarm_test::slurp(std::string(SWARM_SOURCE_DIR) + "/docs/controllers.md");
  REQUIRE_FALSE(doc.empty());
  for (const std::string& name : controller_names()) {
    const auto section = doc.find("## `" + name + "`");
    INFO(name << " (regenerate docs/controllers.md as its header says)");
    REQUIRE(section != std::string::npos);
    const auto end = doc.find("\n## ", section + 1);
    const std::string text = doc.substr(section, end - section);
    for (const ParamSpec& p : make_controller(name)->parameters()) {
      INFO(p.name);
      CHECK(text.find("\n  " + p.name + " ") != std::string::npos);
    }
  }
}
