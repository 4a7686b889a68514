#include "swarm/studies/social_odometry/social_odometry_navigation_controller.h"

namespace swarm {

namespace {
constexpr std::size_t kNest = static_cast<std::size_t>(Area::kNest);
constexpr std::size_t kSource = static_cast<std::size_t>(Area::kSource);
}  // namespace

const char* SocialOdometryNavigationController::state_name(State state) {
  switch (state) {
    case State::kExplore:
      return "explore";
    case State::kGoToSource:
      return "go_to_source";
    case State::kLeaveSource:
      return "leave_source";
    case State::kGoHome:
      return "go_home";
    case State::kLeaveHome:
      return "leave_home";
  }
  return "unknown";
}

std::vector<ParamSpec> SocialOdometryNavigationController::parameters() const {
  return SocialOdometryAgent::study1_parameters();
}

TelemetrySpec SocialOdometryNavigationController::telemetry_spec() const {
  TelemetrySpec spec;
  spec.states = {"explore", "go_to_source", "leave_source", "go_home", "leave_home"};
  spec.odometry = true;
  spec.numbers = SocialOdometryAgent::estimate_numbers();
  spec.numbers.push_back({"round_trips", 0, 1e9, 0, "", "completed nest -> source -> nest trips"});
  return spec;
}

void SocialOdometryNavigationController::init(const ControllerContext& context) {
  nlohmann::json params = default_params();
  if (context.params.is_object()) params.update(context.params);
  agent_.init(context, params, kName);
  reset();
}

void SocialOdometryNavigationController::reset() {
  agent_.reset();
  state_ = State::kExplore;
  leave_heading_rad_ = 0.0;
  trip_stage_ = 0;
  round_trips_ = 0;
}

bool SocialOdometryNavigationController::needs_true_pose() const {
  return agent_.aggregation() == Aggregation::kPerfectInformation;
}

void SocialOdometryNavigationController::enter_leave(State leave) {
  state_ = leave;
  leave_heading_rad_ = agent_.pose().theta_rad;
}

void SocialOdometryNavigationController::update_state(const AreaCrossings& crossings) {
  const SocialOdometryMemory& memory = agent_.memory();
  if (crossings.exited[kNest]) trip_stage_ = 1;
  if (crossings.exited[kSource] && trip_stage_ == 1) trip_stage_ = 2;
  if (crossings.entered[kNest] && trip_stage_ == 2) {
    ++round_trips_;
    trip_stage_ = 0;
  }
  // A few passes so that chained transitions (explore -> go_to_source -> on the source) settle
  // within the step.
  for (int pass = 0; pass < 3; ++pass) {
    const State before = state_;
    const bool both = memory.knows(Area::kNest) && memory.knows(Area::kSource);
    switch (state_) {
      case State::kExplore:
        if (!both) break;
        if (memory.inside(Area::kNest)) {
          enter_leave(State::kLeaveHome);
        } else if (memory.inside(Area::kSource)) {
          enter_leave(State::kLeaveSource);
        } else {
          state_ = memory.last_visited() == Area::kSource ? State::kGoHome : State::kGoToSource;
        }
        break;
      case State::kGoToSource:
        if (!both) {
          state_ = State::kExplore;
        } else if (memory.inside(Area::kSource)) {
          enter_leave(State::kLeaveSource);
        } else if (agent_.reached(Area::kSource)) {
          agent_.memory().forget(Area::kSource);
          state_ = State::kExplore;
        }
        break;
      case State::kGoHome:
        if (!both) {
          state_ = State::kExplore;
        } else if (memory.inside(Area::kNest)) {
          enter_leave(State::kLeaveHome);
        } else if (agent_.reached(Area::kNest)) {
          agent_.memory().forget(Area::kNest);
          state_ = State::kExplore;
        }
        break;
      case State::kLeaveSource:
        if (!memory.inside(Area::kSource)) state_ = both ? State::kGoHome : State::kExplore;
        break;
      case State::kLeaveHome:
        if (!memory.inside(Area::kNest)) state_ = both ? State::kGoToSource : State::kExplore;
        break;
    }
    if (state_ == before) break;
  }
}

ActuatorCommand SocialOdometryNavigationController::step(const SensorFrame& frame) {
  update_state(agent_.begin_step(frame));
  Vec2 goal = Vec2::Zero();
  std::uint8_t needs = 0;
  switch (state_) {
    case State::kExplore:
      goal = agent_.walk_goal();
      needs = agent_.missing();
      break;
    case State::kGoToSource:
      goal = agent_.goal_to(Area::kSource);
      needs = kNeedSource;
      break;
    case State::kLeaveHome:
      goal = agent_.goal_along(leave_heading_rad_);
      needs = kNeedSource;
      break;
    case State::kGoHome:
      goal = agent_.goal_to(Area::kNest);
      needs = kNeedNest;
      break;
    case State::kLeaveSource:
      goal = agent_.goal_along(leave_heading_rad_);
      needs = kNeedNest;
      break;
  }
  return agent_.command(frame, agent_.drive(goal, frame), needs, state_ == State::kExplore);
}

void SocialOdometryNavigationController::telemetry_into(Telemetry& out) const {
  agent_.fill_telemetry(out, static_cast<int>(state_), round_trips_);
}

}  // namespace swarm
