// The controller registry: scenario name -> factory. A study adds its controllers with one line
// each in the table below (or a register_controller() call of its own, as tests do).

#include "swarm/control/controller.h"
#include "swarm/control/random_walk_controller.h"
#include "swarm/robot/registry.h"
#include "swarm/studies/load_balancing/nss_foraging_controller.h"
#include "swarm/studies/naming/nss_naming_controller.h"
#include "swarm/studies/social_odometry/social_odometry_items_controller.h"
#include "swarm/studies/social_odometry/social_odometry_navigation_controller.h"

namespace swarm {

namespace {

using Controllers = Registry<Controller>;

Controllers& registry() {
  static Controllers r({
      {RandomWalkController::kName, Controllers::factory<RandomWalkController>()},
      {SocialOdometryNavigationController::kName,
       Controllers::factory<SocialOdometryNavigationController>()},
      {SocialOdometryItemsController::kName, Controllers::factory<SocialOdometryItemsController>()},
      {NssForagingController::kName, Controllers::factory<NssForagingController>()},
      {NssNamingController::kName, Controllers::factory<NssNamingController>()},
  });
  return r;
}

}  // namespace

std::unique_ptr<Controller> make_controller(const std::string& name) {
  return registry().make(name);
}

std::vector<std::string> controller_names() { return registry().names(); }

bool register_controller(const std::string& name, ControllerFactory factory) {
  return registry().add(name, std::move(factory));
}

}  // namespace swarm
