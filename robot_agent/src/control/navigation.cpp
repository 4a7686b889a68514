#include "swarm/control/navigation.h"

#include <algorithm>
#include <cmath>

#include "swarm/robot/geometry.h"

namespace swarm {

namespace {

/// Unit vector at angle `angle_rad`.
Vec2 unit_at(double angle_rad) { return Vec2(std::cos(angle_rad), std::sin(angle_rad)); }

/// Uniform angle in [-pi, pi), radians.
double uniform_angle(Rng& rng) { return -kPi + 2.0 * kPi * uniform01(rng); }

}  // namespace

Vec2 goal_towards(const Vec2& target) {
  const double norm = target.norm();
  if (norm <= 0.0) return Vec2::Zero();
  return target / norm;
}

double wrapped_cauchy(Rng& rng, double rho) {
  if (rho <= 0.0) return uniform_angle(rng);
  const double u = uniform01(rng);
  // tan(pi (u - 1/2)) is a standard Cauchy variate; scaling it by c = (1 - rho) / (1 + rho) and
  // mapping back through 2 atan gives the wrapped Cauchy of mean resultant length rho.
  const double c = (1.0 - rho) / (1.0 + rho);
  return wrap_angle(2.0 * std::atan(c * std::tan(kPi * (u - 0.5))));
}

RandomWalk::RandomWalk(int period_steps, double rho)
    : period_steps_(std::max(1, period_steps)), rho_(rho) {}

Vec2 RandomWalk::step(Rng& rng, double heading_rad) {
  if (!started_) {
    direction_rad_ = uniform_angle(rng);
    started_ = true;
    steps_left_ = period_steps_;
  } else if (steps_left_ <= 0) {
    direction_rad_ = wrap_angle(direction_rad_ + wrapped_cauchy(rng, rho_));
    steps_left_ = period_steps_;
  }
  --steps_left_;
  return unit_at(direction_rad_ - heading_rad);
}

void RandomWalk::reset() {
  started_ = false;
  steps_left_ = 0;
  direction_rad_ = 0.0;
}

Vec2 long_range_avoidance(const std::vector<NeighbourReading>& neighbours, double max_range_m) {
  Vec2 sum = Vec2::Zero();
  if (max_range_m <= 0.0) return sum;
  for (const NeighbourReading& n : neighbours) {
    if (n.range_m <= 0.0 || n.range_m >= max_range_m) continue;
    const double weight = (max_range_m - n.range_m) / max_range_m;
    sum -= weight * unit_at(n.bearing_rad);
  }
  return sum;
}

Vec2 short_range_avoidance(const std::vector<ProximityReading>& proximity, double range_m) {
  Vec2 sum = Vec2::Zero();
  if (range_m <= 0.0) return sum;
  for (const ProximityReading& p : proximity) {
    if (!p.detected) continue;
    const double distance = std::clamp(p.distance_m, 0.0, range_m);
    const double weight = (range_m - distance) / range_m;
    sum -= weight * unit_at(p.angle_rad);
  }
  return sum;
}

Vec2 direction_vector(const Vec2& goal, const Vec2& long_range, const Vec2& short_range,
                      const DirectionWeights& weights) {
  return weights.goal * goal + weights.long_range * long_range + weights.short_range * short_range;
}

std::pair<double, double> wheel_speeds(const Vec2& direction, const WheelLaw& law) {
  if (direction.norm() < 1e-12) return {0.0, 0.0};
  const double alpha = wrap_angle(std::atan2(direction.y(), direction.x()) + law.aim_offset_rad);
  const double sign = alpha > 0.0 ? 1.0 : (alpha < 0.0 ? -1.0 : 0.0);
  const double turn =
      law.max_turn_rad > 0.0 ? std::min(std::abs(alpha), law.max_turn_rad) / law.max_turn_rad : 1.0;
  const double left = law.base_speed_mps - law.base_speed_mps * turn * sign;
  const double right = law.base_speed_mps + law.base_speed_mps * turn * sign;
  const double max = std::abs(law.max_speed_mps);
  return {std::clamp(left, -max, max), std::clamp(right, -max, max)};
}

WheelLaw default_wheel_law(const RobotSpec& spec) {
  WheelLaw law;
  law.base_speed_mps = spec.max_speed_mps;
  law.max_speed_mps = spec.max_speed_mps;
  law.max_turn_rad = kPi / 2.0;
  law.aim_offset_rad = spec.kind == RobotKind::kEpuck ? -kPi / 6.0 : 0.0;
  return law;
}

std::vector<ParamSpec> navigation_parameters() {
  return {
      integer_param("tau_steps", 10, 1, 1000000, "steps",
                    "random-walk period: a new direction every tau steps (e-puck: 5 tau)"),
      number_param("rho", 0.0, 0.0, 1.0, "",
                   "wrapped Cauchy concentration of the correlated walk; 0: plain walk", true),
      number_param("weight_goal", 1.0, 0.0, 1000.0, "", "w_g, weight of the goal vector"),
      number_param("weight_long_range", 1.0, 0.0, 1000.0, "", "w_l, long-range avoidance"),
      number_param("weight_short_range", 3.0, 0.0, 1000.0, "", "w_s, short-range avoidance"),
      number_param("avoidance_range_m", 1.0, 0.0, 100.0, "m", "D_M of long-range avoidance"),
      number_param("base_speed_mps", -1.0, -1.0, 100.0, "m/s",
                   "omega_b; negative: the robot's maximum speed"),
  };
}

}  // namespace swarm
