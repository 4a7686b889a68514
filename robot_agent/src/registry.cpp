// The controller registry: scenario name -> factory. Adding a controller is one line in kTable.

#include <algorithm>

#include "swarm/control/controller.h"
#include "swarm/control/random_walk_controller.h"
#include "swarm/control/social_odometry_items_controller.h"
#include "swarm/control/social_odometry_navigation_controller.h"

namespace swarm {

namespace {

/// Creates a default-constructed controller of type T.
template <typename T>
std::unique_ptr<Controller> make() {
  return std::make_unique<T>();
}

/// One registered controller: its scenario name and its factory.
struct Registration {
  const char* name;
  std::unique_ptr<Controller> (*factory)();
};

/// Every controller a scenario can name.
constexpr Registration kTable[] = {
    {RandomWalkController::kName, &make<RandomWalkController>},
    {SocialOdometryNavigationController::kName, &make<SocialOdometryNavigationController>},
    {SocialOdometryItemsController::kName, &make<SocialOdometryItemsController>},
};

}  // namespace

std::unique_ptr<Controller> make_controller(const std::string& name) {
  for (const Registration& entry : kTable) {
    if (name == entry.name) return entry.factory();
  }
  return nullptr;
}

std::vector<std::string> controller_names() {
  std::vector<std::string> names;
  for (const Registration& entry : kTable) names.emplace_back(entry.name);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace swarm
