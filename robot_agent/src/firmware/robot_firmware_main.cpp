// robot_firmware: a robot's controller over its hardware layer, with no DDS (docs/firmware.md).
// `--link serial:PATH` or `--link udp:HOST:PORT`: against a running simulation, through its
// robot_gateway; `--hardware marxbot|epuck`: on the robot's own devices. The configuration
// (controller, parameters, seed, robot spec) comes in the hello exchange.

#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>

#include "swarm/control/controller.h"
#include "swarm/firmware/firmware.h"

namespace {
std::atomic<bool> g_stop{false};
}

int main(int argc, char** argv) {
  using namespace swarm;
  CLI::App app{"swarmsim robot firmware: one robot's controller over its hardware layer (no DDS)"};
  std::string link, hardware, params_hash_hex;
  firmware::Identity who;
  std::int64_t id = -1;
  double give_up_s = 60.0;
  firmware::FaultInjection faults;
  app.add_option("--link", link, "Run against a simulation: serial:PATH or udp:HOST:PORT");
  app.add_option("--hardware", hardware, "Run on the robot's own devices: marxbot or epuck")
      ->check(CLI::IsMember({"marxbot", "epuck"}));
  app.add_option("--id", id, "The robot this firmware is (default: the one its gateway serves)");
  app.add_option("--kind", who.robot_kind, "The robot kind it is (default: the run's)")
      ->check(CLI::IsMember({"marxbot", "epuck"}));
  app.add_option("--controller", who.controller, "The controller it must run (default: the run's)");
  app.add_option("--params-hash", params_hash_hex,
                 "Hex hash of the parameters it expects (default: the run's)");
  app.add_option("--give-up-after", give_up_s,
                 "Exit (4) after this long without a gateway (UDP: no message; serial: the line "
                 "gone, as a pty whose gateway exited), s")
      ->capture_default_str();
  app.add_option("--fault-corrupt-at-tick", faults.corrupt_at_tick,
                 "Fault injection: at this tick, also send one message of each kind of bad input");
  app.add_flag_function("--list-controllers", [](std::int64_t) {
    for (const auto& name : controller_names()) std::printf("%s\n", name.c_str());
    std::exit(0);
  }, "Print the controllers built into this firmware");
  CLI11_PARSE(app, argc, argv);
  if (link.empty() == hardware.empty()) {
    std::fprintf(stderr, "robot_firmware: give exactly one of --link URI and --hardware KIND\n");
    return firmware::kExitError;
  }
  if (id >= 0) who.robot_id = static_cast<std::uint32_t>(id);
  if (!params_hash_hex.empty()) who.params_hash = std::stoull(params_hash_hex, nullptr, 16);
  signal(SIGINT, [](int) { g_stop = true; });
  signal(SIGTERM, [](int) { g_stop = true; });
  signal(SIGPIPE, SIG_IGN);
  try {
    std::unique_ptr<firmware::Body> body =
        link.empty() ? firmware::make_hardware_body(*robot_kind_from_string(hardware))
                     : firmware::make_link_body(link, who, give_up_s, faults);
    return firmware::run_firmware(*body, who, g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "robot_firmware: %s\n", e.what());
    return firmware::kExitError;
  }
}
