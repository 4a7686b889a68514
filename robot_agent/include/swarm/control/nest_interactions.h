#pragma once
// Recruitment and cross-inhibition in the nest on the social odometry handshake (spec sections
// 4 and 5), shared by every controller that has them (nss_foraging, nss_naming).
//
// The spec's robots broadcast their source estimate continuously; an uncommitted robot in the
// nest "receiving the source of a committed robot" is recruited with probability P_R, a robot
// committed to source i "receiving a message from a robot committed to source j != i" is
// inhibited with probability P_I. On the handshake (swarm/control/social_odometry.h) a robot
// answers one (caller, area) pair per step, so a given neighbour's source answer reaches a given
// robot only every few steps (every third step, measured, with a single committed neighbour in a
// study-2 nest; less often the more robots call). Drawing only on the steps that carry an
// answer would divide P_R and P_I by that factor, and by more in a crowded nest.
// So the content of an answer and the contact are kept apart:
// - every source answer addressed to this robot (in or out of the nest) is kept as that
//   neighbour's source, in this robot's odometric frame, with its confidence;
// - it stands for what the neighbour broadcasts for `memory_steps` steps after it arrived (a
//   later answer from the same neighbour replaces it);
// - in each step in the nest (ground black), every neighbour heard in this step (a message from
//   it is in the frame) whose source stands is one message received from a committed robot:
//   - uncommitted: one recruitment draw per such neighbour, in sender id order; the first
//     success adopts that neighbour's source (position and confidence) and ends the draws;
//   - committed: one cross-inhibition draw per such neighbour whose source lies farther than
//     same_source_radius_m from the robot's own estimate (another source; robots never know
//     source identities); a success makes the robot forget its source.
// With reset_on_change, a robot whose own commitment changed since its previous step (inhibited,
// recruited, a source found or lost) forgets every standing answer first: only answers arriving
// from then on count. A standing answer stands for a broadcast that goes on; a neighbour
// inhibited at the same time as this robot broadcasts no source any more, and its old answer
// would recruit this robot back at once (in study 3, 83 % of the inhibited robots were
// recruited again in the very next step, by such answers as much as by fresh ones).
// Draws per neighbour heard make both rates grow with the number of committed robots met, the
// mass action of the honeybee model (recruitment ~ P_R N_U N_i, inhibition ~ P_I N_i N_j).
// Aggregation is unchanged: a committed robot aggregates the answers about its own source; the
// other source answers addressed to it, and every source answer to an uncommitted robot, are
// taken off the frame (their calls are kept: the robot still answers the sender).
//
// Per visit (params.per_visit; spec 5, "Nest interactions", from Reina et al. 2015): no draw
// per step. The controller opens a visit when the robot reaches the nest (begin_visit()) and
// keeps it in the nest for a dwell; every step of it, after sort(), dwell() ends the dwell with
// probability p_leave. While the robot is on the nest's ground, sort() keeps as this step's
// messages the neighbours heard whose source stands (the messages of committed robots, as
// above; uncommitted robots broadcast no source). At the dwell's end ONE of them is taken,
// uniformly among those of the last step in the nest, or, if that step had none, among every
// one of the last fallback_steps steps (each neighbour heard in a step is one message), and
// one draw decides: uncommitted, P_R (adopt the sender's source); committed and the sender's
// source another, P_I (forget the own); else nothing. The robot then leaves (the controller:
// committed to its source, uncommitted to explore), so it is recruited or inhibited at most
// once per visit and an inhibited robot can only be recruited on a later visit.

#include <cstdint>
#include <string>
#include <vector>

#include "swarm/control/social_odometry.h"
#include "swarm/robot/random.h"
#include "swarm/robot/types.h"

namespace swarm {

/// What NestInteractions::sort() decided in one step.
struct NestDecision {
  int recruitment_draws = 0;  ///< uncommitted, in the nest: one per committed neighbour heard
  bool recruited = false;     ///< a recruitment draw succeeded: adopt `adopted`
  Belief adopted;             ///< the recruiting neighbour's source (odometric frame)
  int inhibition_draws = 0;   ///< committed, in the nest: one per neighbour of another source
  bool inhibited = false;     ///< an inhibition draw succeeded: forget the source
  bool dwell_over = false;    ///< per visit: dwell() ended the dwell (the robot leaves)
  int messages = 0;           ///< per visit, at the dwell's end: messages the one was picked from
};

/// The parameters of the nest interactions.
struct NestInteractionParams {
  double p_recruit = 0.02;            ///< P_R per committed neighbour heard per step
  double p_inhibit = 0.02;            ///< P_I per neighbour of another source heard per step
  double same_source_radius_m = 2.0;  ///< a source this close to one's own is the same, m
  int memory_steps = 20;              ///< steps a neighbour's source answer stands
  bool reset_on_change = false;       ///< own commitment changed: earlier answers stand no more
  bool per_visit = false;             ///< one decision per nest visit (file comment) instead
  double p_leave = 0.009;             ///< per visit: the dwell ends with this per step
  int fallback_steps = 10;            ///< per visit: "the last second", steps
};

/// Reads the controllers' `nest_interaction` choice: true for "per_visit", false for
/// "per_message"; throws std::invalid_argument (prefixed with `who`) otherwise.
bool parse_nest_interaction(const std::string& value, const std::string& who);

/// One robot's view of its neighbours' sources and the draws of the file comment.
class NestInteractions {
 public:
  /// Forgets every neighbour's source.
  void reset();
  /// One step (call once per step, before aggregation). Appends `frame`'s messages to `out`
  /// with the source answers sorted as in the file comment. `use_answers` false: every source
  /// answer is taken off and nothing is drawn. `own` is the robot's source estimate and
  /// `pose_at_send` its odometric pose when the messages were measured (the previous tick).
  NestDecision sort(const SensorFrame& frame, bool use_answers, bool is_committed,
                    const Belief& own, const Pose& pose_at_send,
                    const NestInteractionParams& params, Rng& rng,
                    std::vector<ReceivedMessage>& out);
  /// Per visit: the robot reached the nest; messages heard before count no more.
  void begin_visit();
  /// Per visit: one step of the dwell (call after sort() in every step of it). With probability
  /// params.p_leave the dwell ends (dwell_over) and the one message decides (file comment);
  /// the visit's messages are then forgotten. `own` is the robot's source estimate.
  NestDecision dwell(bool is_committed, const Belief& own, const NestInteractionParams& params,
                     Rng& rng);
  /// Per visit: messages kept for the current dwell (this step's and the last steps').
  std::size_t visit_messages() const { return visit_.size(); }

 private:
  struct Known {
    RobotId sender = 0;
    Belief source;               // odometric frame of this robot
    std::uint64_t answered = 0;  // step of the answer
  };
  std::vector<Known> known_;  // sorted by sender
  std::uint64_t step_ = 0;
  std::vector<RobotId> heard_;
  bool was_committed_ = false;  // is_committed of the previous sort()
  struct Heard {                // per visit: one message of a committed neighbour
    std::uint64_t step = 0;     // the sort() step it was heard in
    Belief source;
  };
  std::vector<Heard> visit_;        // per visit, oldest first
  std::uint64_t last_nest_step_ = 0;  // per visit: last sort() step on the nest's ground
};

}  // namespace swarm
