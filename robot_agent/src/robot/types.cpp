#include "swarm/robot/types.h"

#include <string_view>

namespace swarm {

void copy_all_but_messages(const SensorFrame& from, SensorFrame& to) {
#define SWARM_COPY_FIELD(name) \
  if constexpr (std::string_view(#name) != "messages") to.name = from.name;
#define SWARM_COPY_BOUNDED(name, ...) SWARM_COPY_FIELD(name)
  SWARM_SENSOR_FRAME_FIELDS(SWARM_COPY_FIELD, SWARM_COPY_BOUNDED)
#undef SWARM_COPY_BOUNDED
#undef SWARM_COPY_FIELD
  to.messages.clear();
}

}  // namespace swarm
