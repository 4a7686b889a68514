#pragma once
// Social-odometry source answers to robot 0, built as a neighbour sends them (spec 3.1), for the
// controller tests.

#include "swarm/control/social_odometry.h"
#include "swarm/robot/geometry.h"

namespace swarm_test {

/// An answer from robot `sender`, seen by robot 0 at bearing 0 and `range_m` away, about the
/// source, which then lies at (x, 0) in robot 0's frame: the source is ahead of the sender
/// (alpha = pi) for x >= range_m, behind it (alpha = 0) otherwise.
inline swarm::ReceivedMessage source_answer(swarm::RobotId sender, double x, double range_m) {
  swarm::SocialMessage m;
  m.has_answer = true;
  m.area = swarm::Area::kSource;
  m.target = 0;
  const bool ahead = x >= range_m;
  m.shared.distance_m = ahead ? x - range_m : range_m - x;
  m.shared.alpha_rad = ahead ? swarm::kPi : 0.0;
  m.confidence = 1.0;
  swarm::ReceivedMessage r;
  r.sender = sender;
  r.range_m = range_m;
  r.bearing_rad = 0.0;
  swarm::encode_social_message(m, r.payload);
  return r;
}

}  // namespace swarm_test
