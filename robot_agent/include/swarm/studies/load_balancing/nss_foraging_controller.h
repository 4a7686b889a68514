#pragma once
// The "nss_foraging" controller: study 2, honeybee nest-site-selection load balancing over
// renewable item sources (spec section 4). Macro states uncommitted / committed (committed:
// the robot knows a source), behaviours explore, to source, pick up, to nest, in nest; nest and
// source estimates by social odometry with the Weighted Average (SocialOdometryAgent, spec 3).
//
// Message format. The payload is study 1's SocialMessage, unchanged (swarm/control/
// social_odometry.h; 1 byte for a call, 9 with an answer, within the 10-byte payload):
//   byte 0     flags: bit 0 needs the nest, bit 1 needs the source, bit 2 carries an answer,
//              bit 3 answer area (0 nest, 1 source), bits 4-7 the tag 0x5
//   bytes 1-2  uint16 LE target: id (mod 65536) of the robot the answer is for
//   bytes 3-4  uint16 LE dy^i: the answering robot's distance to the area, mm
//   bytes 5-6  int16 LE alpha = phi^i - gamma^i, units of pi/32767 rad
//   bytes 7-8  uint16 LE confidence, q = round(4096 log2(d / 0.01 m)), d = 1/c
//   byte 9     unused (never sent)
// How this controller uses it ("broadcast the estimates continuously", spec 4): every robot
// calls for the nest in every step; a committed robot calls for the source in every step; an
// uncommitted robot calls for the source only while in the nest (where recruitment happens);
// every robot answers every call it can (it shares all it knows). A source answer comes only
// from a robot that knows a source, i.e. a committed one; that is what "receiving the source of
// a committed robot" means here. Whether an answer is about the receiver's own source or
// another one is decided in the receiver's odometric frame: the received estimate lies within
// same_source_radius_m of its own source estimate or not (robots never know source identities).
//
// Per step (Delta t = 0.1 s), in this order:
// 1. Source answers addressed to this robot are sorted before aggregation, and recruitment
//    (P_R = p_recruit) and cross-inhibition (P_I = p_inhibit) drawn in the nest, as
//    swarm/control/nest_interactions.h says: a neighbour's source answer stands for its
//    broadcast for answer_memory_steps; in the nest, every committed neighbour heard in the step
//    is one recruitment draw for an uncommitted robot (the first success adopts that
//    neighbour's source: committed), and every neighbour of another source one
//    cross-inhibition draw for a committed robot (a success: it forgets its source). A
//    committed robot aggregates (WA) the answers about its own source; other source answers are
//    ignored for aggregation. Nest answers are always aggregated. Ignored answers keep their
//    call (the robot still answers the sender).
// 2. Odometry, ground sensor (the nest is stored on leaving it, mean of entry and exit).
// 3. A committed robot abandons its source with probability P_L = p_abandon (forgets it, goes
//    to the nest, keeping any item it carries).
// 4. Behaviour transitions:
//    - explore (correlated random walk, wrapped Cauchy rho): uncommitted, an item in camera
//      sight is a discovery: the robot commits (stores the source as the mean of the items in
//      sight) and picks up; otherwise, knowing the nest, it goes to the nest with probability
//      P_G = p_go_home. Committed (it lost the nest): explores until it knows the nest, then to
//      source. Holding an item: to nest once the nest is known.
//    - to_source: head to the source estimate; items in sight: pick_up; reaching the estimate
//      (arrival_radius_m) without an item in sight: the source is empty, forget it
//      (uncommitted) and explore.
//    - pick_up: drive to the closest item in sight (tracked from step to step in the odometric
//      frame), ask the gripper to grab within radius + grab_reach_m; a grab that fails is
//      retried, and after pickup_retries failures another item (a random one of those in
//      sight not within 0.15 m of the failed one) is chosen; pickup_patience_steps steps
//      without a grab count as one failure (an item other items or robots keep out of reach).
//      Holding: store the source as the mean of the items in sight at the grab and go to the nest.
//      No item in sight: to_source (committed) or explore.
//    - to_nest: head to the nest estimate; on the nest: in_nest; reaching the estimate
//      without the nest: forget it and explore.
//    - in_nest: drop the item at once if holding one, then random walk until out of the nest;
//      then committed: to_source, uncommitted: explore. With nest_interaction per_visit (not
//      the default; spec 4 keeps per-message draws) the visit is study 3's dwell instead: a
//      random walk confined to the nest (off it: head to the nest estimate) ended with
//      p_leave_nest per step, recruitment or cross-inhibition decided once at its end from one
//      message heard (nest_interactions.h), step 1 then drawing nothing.
// Forced modes (`force`): "uncommitted": a discovery sends the robot to the nest, the source is
// never stored and source answers are never used (no recruitment); items in sight in two steps
// in a row are one discovery (a robot that cannot head home because it lost the nest stays in
// explore); "committed_perfect": the
// robot knows the true nest and source `perfect_source` at every step (the oracle, as study 1's
// "pi"; no messages), never abandons, is never inhibited and never forgets its source.
//
// Parameters: the navigation ones (spec 2; rho defaults to 0.5 here, the correlated walk of
// spec 4), arrival_radius_m, communicate, and p_go_home, p_abandon, p_recruit, p_inhibit,
// force, perfect_source, same_source_radius_m, answer_memory_steps, grab_reach_m, pickup_retries
// (see parameters()).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "swarm/control/controller.h"
#include "swarm/control/nest_interactions.h"
#include "swarm/studies/social_odometry/social_odometry_agent.h"

namespace swarm {

/// Study 2's PFSM (spec 4) with social odometry (WA) for the nest and one source.
class NssForagingController : public Controller {
 public:
  /// Scenario name of this controller.
  static constexpr const char* kName = "nss_foraging";
  /// Behaviours, in telemetry order.
  enum class State { kExplore, kToSource, kPickUp, kToNest, kInNest };
  /// Forced modes of the baselines (spec 7), in the order of `force`'s declared choices.
  enum class Force { kNone, kUncommitted, kCommittedPerfect };
  /// Telemetry name of a state ("explore", "to_source", "pick_up", "to_nest", "in_nest").
  static const char* state_name(State state);

  /// The parameters with their ranges.
  std::vector<ParamSpec> parameters() const override;
  /// The states, the odometric pose, SocialOdometryAgent::estimate_numbers(), then
  /// "items_delivered", "discoveries", "recruitments", "abandonments" and
  /// "empty_source_losses" (cumulative counts of this robot: the gains and losses of the
  /// committed population, summed by the nss_foraging measure).
  TelemetrySpec telemetry_spec() const override;
  /// The nss_foraging measure.
  std::vector<std::string> default_measures() const override { return {"nss_foraging"}; }
  /// Reads the parameters; throws std::invalid_argument on a bad value.
  void init(const ControllerContext& context) override;
  /// One control step (the order is in this file's header comment).
  ActuatorCommand step(const SensorFrame& frame) override;
  /// Back to the state right after init().
  void reset() override;
  /// State, odometric pose, estimates, items delivered, discoveries, recruitments,
  /// abandonments, empty-source losses.
  void telemetry_into(Telemetry& out) const override;
  /// True with force "committed_perfect".
  bool needs_true_pose() const override { return force_ == Force::kCommittedPerfect; }

  /// Current behaviour.
  State state() const { return state_; }
  /// True when the robot knows a source (committed).
  bool committed() const { return agent_.memory().knows(Area::kSource); }
  /// The forced mode.
  Force force() const { return force_; }
  /// Recruitment draws made (uncommitted, in the nest: one per committed neighbour heard).
  std::uint64_t recruitment_draws() const { return recruitment_draws_; }
  /// Recruitment draws that succeeded.
  std::uint64_t recruitments() const { return recruitments_; }
  /// Cross-inhibition draws made (committed, in the nest: one per neighbour of another source).
  std::uint64_t inhibition_draws() const { return inhibition_draws_; }
  /// Cross-inhibition draws that succeeded.
  std::uint64_t inhibitions() const { return inhibitions_; }
  /// Abandonments (P_L) so far.
  std::uint64_t abandonments() const { return abandonments_; }
  /// Discoveries so far (items found while exploring uncommitted).
  std::uint64_t discoveries() const { return discoveries_; }
  /// Committed robots that found their source empty and turned uncommitted, so far.
  std::uint64_t empty_source_losses() const { return empty_losses_; }
  /// The shared core (memory, odometry), read-only.
  const SocialOdometryAgent& agent() const { return agent_; }

 private:
  void sort_messages(const SensorFrame& frame);
  void update_state(const SensorFrame& frame);
  bool draw(double p);
  Vec2 blob_odometric(const CameraBlob& blob) const;
  Vec2 blobs_mean(const SensorFrame& frame) const;

  SocialOdometryAgent agent_;
  double p_go_home_ = 0.001;
  double p_abandon_ = 0.001;
  Force force_ = Force::kNone;
  NestInteractions nest_;
  NestInteractionParams nest_params_;
  double grab_reach_m_ = 0.06;
  int pickup_retries_ = 3;
  int pickup_patience_steps_ = 30;

  State state_ = State::kExplore;
  SensorFrame sorted_;         // the frame with its messages sorted (buffers reused)
  bool inhibited_ = false;     // this step's inhibition draw succeeded
  bool dwell_over_ = false;    // per visit: this step ended the dwell
  bool saw_items_ = false;     // items were in sight in the previous step
  bool grab_pending_ = false;  // a grab was asked last step
  Vec2 grab_mean_{0.0, 0.0};   // odometric: mean of the items in sight at that grab
  bool has_target_ = false;    // pick_up: an item is tracked
  Vec2 target_{0.0, 0.0};      // odometric position of the tracked item
  Vec2 failed_{0.0, 0.0};      // odometric position of the item given up on
  bool has_failed_ = false;
  int failures_ = 0;
  int pickup_steps_ = 0;       // pick_up steps since the last failure
  std::uint32_t delivered_ = 0;
  std::uint64_t discoveries_ = 0;
  std::uint64_t recruitment_draws_ = 0, recruitments_ = 0;
  std::uint64_t inhibition_draws_ = 0, inhibitions_ = 0;
  std::uint64_t abandonments_ = 0, empty_losses_ = 0;
};

}  // namespace swarm
