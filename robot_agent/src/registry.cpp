// The controller registry: scenario name -> factory. Adding a controller is one line in
// built_in() (or a register_controller() call of its own, as tests do).

#include <algorithm>
#include <map>
#include <mutex>

#include "swarm/control/controller.h"
#include "swarm/control/nss_foraging_controller.h"
#include "swarm/control/nss_naming_controller.h"
#include "swarm/control/random_walk_controller.h"
#include "swarm/control/social_odometry_items_controller.h"
#include "swarm/control/social_odometry_navigation_controller.h"

namespace swarm {

namespace {

template <typename T>
ControllerFactory make() {
  return [] { return std::make_unique<T>(); };
}

struct Registry {
  std::mutex mutex;
  std::map<std::string, ControllerFactory> factories;
};

Registry& registry() {
  static Registry r{{},
                    {
                        {RandomWalkController::kName, make<RandomWalkController>()},
                        {SocialOdometryNavigationController::kName,
                         make<SocialOdometryNavigationController>()},
                        {SocialOdometryItemsController::kName, make<SocialOdometryItemsController>()},
                        {NssForagingController::kName, make<NssForagingController>()},
                        {NssNamingController::kName, make<NssNamingController>()},
                    }};
  return r;
}

}  // namespace

std::unique_ptr<Controller> make_controller(const std::string& name) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.factories.find(name);
  return it == r.factories.end() ? nullptr : it->second();
}

std::vector<std::string> controller_names() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

bool register_controller(const std::string& name, ControllerFactory factory) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.factories.emplace(name, std::move(factory)).second;
}

}  // namespace swarm
