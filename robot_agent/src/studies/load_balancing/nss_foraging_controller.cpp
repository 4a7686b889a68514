#include "swarm/studies/load_balancing/nss_foraging_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "swarm/control/odometry.h"

namespace swarm {

namespace {

constexpr double kOtherItemM = 0.15;  // m: after failures, the next item is at least this far

}  // namespace

const char* NssForagingController::state_name(State state) {
  switch (state) {
    case State::kExplore:
      return "explore";
    case State::kToSource:
      return "to_source";
    case State::kPickUp:
      return "pick_up";
    case State::kToNest:
      return "to_nest";
    case State::kInNest:
      return "in_nest";
  }
  return "unknown";
}

std::vector<ParamSpec> NssForagingController::parameters() const {
  // The shared core's, less the mechanism (always the Weighted Average here, the oracle with
  // force committed_perfect).
  std::vector<ParamSpec> p = SocialOdometryAgent::nss_parameters("4");
  p.push_back(number_param("p_go_home", 0.001, 0.0, 1.0, "",
                           "P_G per step: an uncommitted explorer heads to the nest"));
  p.push_back(number_param("p_abandon", 0.001, 0.0, 1.0, "",
                           "P_L per step: a committed robot forgets its source"));
  p.push_back(number_param("p_recruit", 0.02, 0.0, 1.0, "",
                           "P_R per committed neighbour heard per step in the nest: an uncommitted "
                           "robot adopts its source"));
  p.push_back(number_param("p_inhibit", 0.02, 0.0, 1.0, "",
                           "P_I per neighbour of another source heard per step in the nest: a "
                           "committed robot forgets its own"));
  p.push_back(choice_param("force", "none", {"none", "uncommitted", "committed_perfect"},
                           "baselines: never remember a source, or know nest and perfect_source always"));
  p.push_back(integer_param("perfect_source", 0, 0, 63, "",
                            "with force committed_perfect: index of the source the robots know"));
  p.push_back(number_param("same_source_radius_m", 2.0, 0.0, 100.0, "m",
                           "a received source estimate this close to one's own is the same source"));
  p.push_back(integer_param("answer_memory_steps", 20, 0, 100000, "steps",
                            "a neighbour's source answer stands for its broadcast this long "
                            "(recruitment and cross-inhibition, nest_interactions.h)"));
  p.push_back(choice_param("nest_interaction", "per_message", {"per_message", "per_visit"},
                           "recruitment and cross-inhibition: a draw per message heard in the nest "
                           "(spec 4); per_visit: once per visit, after a dwell, from one message"));
  p.push_back(number_param("p_leave_nest", 0.009, 0.0, 1.0, "",
                           "per_visit: the dwell in the nest ends with this per step"));
  p.push_back(number_param("grab_reach_m", 0.06, 0.0, 1.0, "m",
                           "grab when an item centre is within robot radius + this"));
  p.push_back(integer_param("pickup_retries", 3, 1, 1000, "",
                            "failed grabs of one item before choosing another"));
  p.push_back(integer_param("pickup_patience_steps", 30, 1, 100000, "steps",
                            "pick_up steps without a grab that count as one failed grab"));
  return p;
}

TelemetrySpec NssForagingController::telemetry_spec() const {
  TelemetrySpec spec;
  spec.states = {"explore", "to_source", "pick_up", "to_nest", "in_nest"};
  spec.odometry = true;
  spec.numbers = SocialOdometryAgent::estimate_numbers();
  spec.numbers.push_back({"items_delivered", 0, 1e9, 0, "", "items this robot dropped in the nest"});
  spec.numbers.push_back(
      {"discoveries", 0, 1e9, 0, "", "sources this robot found while exploring uncommitted"});
  spec.numbers.push_back(
      {"recruitments", 0, 1e9, 0, "", "times this robot was recruited in the nest (P_R)"});
  spec.numbers.push_back(
      {"abandonments", 0, 1e9, 0, "", "times this robot abandoned its source (P_L)"});
  spec.numbers.push_back({"empty_source_losses", 0, 1e9, 0, "",
                          "times this robot reached its source estimate, saw no item and "
                          "turned uncommitted"});
  return spec;
}

void NssForagingController::init(const ControllerContext& context) {
  const ParamValues params(kName, parameters(), context.params);
  p_go_home_ = params.number("p_go_home");
  p_abandon_ = params.number("p_abandon");
  nest_params_.p_recruit = params.number("p_recruit");
  nest_params_.p_inhibit = params.number("p_inhibit");
  force_ = params.choice<Force>("force");
  nest_params_.per_visit = parse_nest_interaction(
      params.all().at("nest_interaction").get<std::string>(), std::string(kName) + ": ");
  nest_params_.p_leave = params.number("p_leave_nest");
  nest_params_.fallback_steps =
      std::max(1, static_cast<int>(std::lround(1.0 / context.dt_s)));  // the last second
  nest_params_.same_source_radius_m = params.number("same_source_radius_m");
  nest_params_.memory_steps = params.integer("answer_memory_steps");
  grab_reach_m_ = params.number("grab_reach_m");
  pickup_retries_ = params.integer("pickup_retries");
  pickup_patience_steps_ = params.integer("pickup_patience_steps");
  // The shared core: Weighted Average, or the oracle for the perfect-information baseline.
  const nlohmann::json core = SocialOdometryAgent::nss_core_params(
      params.all(), force_ == Force::kCommittedPerfect ? "pi" : "wa",
      params.integer("perfect_source"));
  agent_.init(context, core, kName);
  reset();
}

void NssForagingController::reset() {
  agent_.reset();
  nest_.reset();
  state_ = State::kExplore;
  inhibited_ = grab_pending_ = has_target_ = has_failed_ = saw_items_ = false;
  failures_ = pickup_steps_ = 0;
  delivered_ = 0;
  discoveries_ = recruitment_draws_ = recruitments_ = 0;
  inhibition_draws_ = inhibitions_ = abandonments_ = empty_losses_ = 0;
}

bool NssForagingController::draw(double p) { return uniform01(agent_.rng()) < p; }

Vec2 NssForagingController::blob_odometric(const CameraBlob& b) const {
  return to_odometric(agent_.pose(),
                      b.range_m * Vec2(std::cos(b.bearing_rad), std::sin(b.bearing_rad)));
}

Vec2 NssForagingController::blobs_mean(const SensorFrame& frame) const {
  Vec2 sum = Vec2::Zero();
  for (const CameraBlob& b : frame.blobs) sum += blob_odometric(b);
  return sum / static_cast<double>(frame.blobs.size());
}

void NssForagingController::sort_messages(const SensorFrame& frame) {
  // Every field but the messages is the frame's; source answers are sorted (header comment, 1).
  copy_all_but_messages(frame, sorted_);
  inhibited_ = dwell_over_ = false;
  if (force_ == Force::kCommittedPerfect) return;  // the oracle; no messages are read

  // Messages were measured at the previous tick: the pose before this frame's odometry.
  NestDecision d =
      nest_.sort(frame, force_ == Force::kNone, committed(), agent_.memory().belief(Area::kSource),
                 agent_.pose(), nest_params_, agent_.rng(), sorted_.messages);
  if (nest_params_.per_visit && state_ == State::kInNest && force_ == Force::kNone) {
    d = nest_.dwell(committed(), agent_.memory().belief(Area::kSource), nest_params_, agent_.rng());
    dwell_over_ = d.dwell_over;
  }
  recruitment_draws_ += static_cast<std::uint64_t>(d.recruitment_draws);
  inhibition_draws_ += static_cast<std::uint64_t>(d.inhibition_draws);
  if (d.recruited) {
    agent_.memory().set(Area::kSource, d.adopted);  // aggregated as an answer would be
    ++recruitments_;
  }
  if (d.inhibited) {
    ++inhibitions_;
    inhibited_ = true;
  }
}

void NssForagingController::update_state(const SensorFrame& frame) {
  SocialOdometryMemory& memory = agent_.memory();
  const bool holding = frame.gripper_holding;
  const bool perfect = force_ == Force::kCommittedPerfect;
  const bool items_in_sight = !frame.blobs.empty();
  for (int pass = 0; pass < 3; ++pass) {
    const State before = state_;
    const bool is_committed = committed();
    switch (state_) {
      case State::kExplore:
        if (holding) {
          if (memory.inside(Area::kNest)) {
            state_ = State::kInNest;
          } else if (memory.knows(Area::kNest)) {
            state_ = State::kToNest;
          }
        } else if (is_committed) {
          if (memory.knows(Area::kNest)) state_ = State::kToSource;
        } else if (items_in_sight && !(force_ == Force::kUncommitted && saw_items_)) {
          // A forced-uncommitted robot that cannot head home (nest unknown) stays here: items
          // still in sight since the last step are the same discovery.
          ++discoveries_;
          if (force_ == Force::kUncommitted) {
            state_ = memory.knows(Area::kNest) ? State::kToNest : State::kExplore;
          } else {
            memory.store(Area::kSource, blobs_mean(frame));
            state_ = State::kPickUp;
          }
        } else if (memory.knows(Area::kNest) && draw(p_go_home_)) {
          state_ = State::kToNest;
        }
        break;
      case State::kToSource:
        if (holding) {
          state_ = memory.knows(Area::kNest) ? State::kToNest : State::kExplore;
        } else if (!is_committed) {
          state_ = State::kExplore;
        } else if (items_in_sight) {
          state_ = State::kPickUp;
        } else if (agent_.reached(Area::kSource) && !perfect) {
          memory.forget(Area::kSource);  // the source is empty: uncommitted
          ++empty_losses_;
          state_ = State::kExplore;
        }
        break;
      case State::kPickUp:
        if (holding) {
          state_ = memory.knows(Area::kNest) ? State::kToNest : State::kExplore;
        } else if (!items_in_sight) {
          state_ = is_committed ? State::kToSource : State::kExplore;
        }
        break;
      case State::kToNest:
        if (!memory.knows(Area::kNest)) {
          state_ = State::kExplore;
        } else if (memory.inside(Area::kNest)) {
          state_ = State::kInNest;
        } else if (agent_.reached(Area::kNest) && !perfect) {
          memory.forget(Area::kNest);
          state_ = State::kExplore;
        }
        break;
      case State::kInNest:
        // Per visit (not in the baselines) the dwell ends the visit, else leaving the nest.
        if (nest_params_.per_visit && force_ == Force::kNone ? dwell_over_
                                                             : !memory.inside(Area::kNest)) {
          if (holding) {
            state_ = State::kToNest;
          } else {
            state_ = is_committed ? State::kToSource : State::kExplore;
          }
        }
        break;
    }
    if (state_ == before) break;
  }
  saw_items_ = items_in_sight;
  if (state_ != State::kPickUp) {
    has_target_ = has_failed_ = false;
    failures_ = pickup_steps_ = 0;
  }
}

ActuatorCommand NssForagingController::step(const SensorFrame& frame) {
  sort_messages(frame);
  agent_.begin_step(sorted_);
  SocialOdometryMemory& memory = agent_.memory();
  const bool holding = frame.gripper_holding;
  const bool perfect = force_ == Force::kCommittedPerfect;
  if (inhibited_) memory.forget(Area::kSource);
  // A grab asked last step shows in this frame.
  if (grab_pending_) {
    if (holding) {
      if (force_ != Force::kUncommitted) memory.store(Area::kSource, grab_mean_);
    } else {
      ++failures_;
    }
  }
  grab_pending_ = false;
  if (force_ == Force::kUncommitted) memory.forget(Area::kSource);  // never remembered
  if (!perfect && committed() && draw(p_abandon_)) {
    ++abandonments_;
    memory.forget(Area::kSource);
    state_ = State::kToNest;
  }
  const State before = state_;
  update_state(frame);
  if (nest_params_.per_visit && state_ == State::kInNest && before != State::kInNest) {
    nest_.begin_visit();
  }

  Vec2 goal = Vec2::Zero();
  bool short_range = true;
  GripperAction gripper = GripperAction::kNone;
  switch (state_) {
    case State::kExplore:
      goal = agent_.walk_goal();
      break;
    case State::kToSource:
      if (!agent_.reached(Area::kSource)) goal = agent_.goal_to(Area::kSource);
      break;
    case State::kPickUp: {
      // The tracked item is the blob closest to where it was; after failures, another one.
      // Driving at an item that cannot be reached (other items or robots in the way) for
      // pickup_patience_steps counts as a failed grab too.
      if (++pickup_steps_ >= pickup_patience_steps_) {
        pickup_steps_ = 0;
        ++failures_;
      }
      if (failures_ >= pickup_retries_) {
        failed_ = target_;
        has_failed_ = true;
        has_target_ = false;
        failures_ = 0;
      }
      const Vec2 here = agent_.pose().x_m * Vec2::UnitX() + agent_.pose().y_m * Vec2::UnitY();
      const CameraBlob* best = nullptr;
      double best_d = 0.0;
      for (const CameraBlob& b : frame.blobs) {
        const Vec2 q = blob_odometric(b);
        if (has_failed_ && !has_target_ && (q - failed_).norm() < kOtherItemM &&
            frame.blobs.size() > 1) {
          continue;
        }
        const double d = has_target_ ? (q - target_).norm() : (q - here).norm();
        if (has_failed_ && !has_target_) {
          // Another item: a random one of those not given up on (reachable ones differ).
          const double key = uniform01(agent_.rng());
          if (!best || key < best_d) {
            best = &b;
            best_d = key;
          }
          continue;
        }
        if (!best || d < best_d) {
          best = &b;
          best_d = d;
        }
      }
      if (!best) best = &frame.blobs.front();
      target_ = blob_odometric(*best);
      has_target_ = true;
      goal = Vec2(std::cos(best->bearing_rad), std::sin(best->bearing_rad));
      short_range = false;
      if (best->range_m <= agent_.context().spec.radius_m + grab_reach_m_) {
        gripper = GripperAction::kGrab;
        grab_pending_ = true;
        grab_mean_ = blobs_mean(frame);
      }
      break;
    }
    case State::kToNest:
      goal = agent_.goal_to(Area::kNest);
      break;
    case State::kInNest:
      // Per visit, the dwell's walk is confined to the nest: off its ground, head back in.
      goal = nest_params_.per_visit && force_ == Force::kNone && !memory.inside(Area::kNest)
                 ? agent_.goal_to(Area::kNest)
                 : agent_.walk_goal();
      if (holding) {
        gripper = GripperAction::kDrop;
        ++delivered_;
      }
      break;
  }
  // Calls: the nest always; the source when committed, or uncommitted in the nest.
  std::uint8_t needs = kNeedNest;
  if (force_ != Force::kUncommitted &&
      (committed() || frame.ground == GroundColour::kBlack)) {
    needs |= kNeedSource;
  }
  ActuatorCommand command =
      agent_.command(frame, agent_.drive(goal, frame, short_range), needs, true);
  command.gripper = gripper;
  return command;
}

void NssForagingController::telemetry_into(Telemetry& out) const {
  agent_.fill_telemetry(out, static_cast<int>(state_), delivered_);
  out.numbers.push_back(static_cast<double>(discoveries_));
  out.numbers.push_back(static_cast<double>(recruitments_));
  out.numbers.push_back(static_cast<double>(abandonments_));
  out.numbers.push_back(static_cast<double>(empty_losses_));
}

}  // namespace swarm
