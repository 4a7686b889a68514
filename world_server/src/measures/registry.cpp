// The studies' measures: a study adds its measure with one line in this table (or a
// register_measure() call of its own, as tests do).

#include "swarm/measures/load_balancing/nss_foraging_measure.h"
#include "swarm/measures/naming/nss_naming_measure.h"
#include "swarm/measures/social_odometry/social_odometry_measure.h"
#include "swarm/robot/registry.h"
#include "swarm/run/measure.h"

namespace swarm {

std::map<std::string, MeasureFactory> built_in_study_measures() {
  using Measures = Registry<Measure>;
  return {
      {SocialOdometryMeasure::kName, Measures::factory<SocialOdometryMeasure>()},
      {NssForagingMeasure::kName, Measures::factory<NssForagingMeasure>()},
      {NssNamingMeasure::kName, Measures::factory<NssNamingMeasure>()},
  };
}

}  // namespace swarm
