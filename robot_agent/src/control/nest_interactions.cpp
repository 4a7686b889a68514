#include "swarm/control/nest_interactions.h"

#include <algorithm>

#include "swarm/control/odometry.h"

namespace swarm {

void NestInteractions::reset() {
  known_.clear();
  heard_.clear();
  step_ = 0;
  was_committed_ = false;
}

NestDecision NestInteractions::sort(const SensorFrame& frame, bool use_answers, bool is_committed,
                                    const Belief& own, const Pose& pose_at_send,
                                    const NestInteractionParams& params, Rng& rng,
                                    std::vector<ReceivedMessage>& out) {
  NestDecision d;
  if (params.reset_on_change && step_ > 0 && is_committed != was_committed_) known_.clear();
  was_committed_ = is_committed;
  ++step_;
  const auto self = static_cast<std::uint16_t>(frame.robot_id & 0xffffu);
  heard_.clear();
  SocialMessage m;
  std::vector<std::uint8_t> call;
  for (const ReceivedMessage& r : frame.messages) {
    heard_.push_back(r.sender);
    if (!decode_social_message(r.payload, m) || !m.has_answer || m.area != Area::kSource ||
        m.target != self) {
      out.push_back(r);
      continue;
    }
    const Belief source{
        to_odometric(pose_at_send, receive_area(m.shared, r.range_m, r.bearing_rad)), m.confidence};
    if (use_answers) {
      auto it = std::lower_bound(known_.begin(), known_.end(), r.sender,
                                 [](const Known& k, RobotId id) { return k.sender < id; });
      if (it == known_.end() || it->sender != r.sender)
        it = known_.insert(it, Known{r.sender, source, step_});
      it->source = source;
      it->answered = step_;
    }
    if (use_answers && is_committed &&
        (source.position - own.position).norm() <= params.same_source_radius_m) {
      out.push_back(r);         // about its own source: aggregated
    } else if (m.needs != 0) {  // keep the call, drop the answer
      SocialMessage only_call;
      only_call.needs = m.needs;
      encode_social_message(only_call, call);
      out.push_back(r);
      out.back().payload = call;
    }
  }
  const auto memory = static_cast<std::uint64_t>(std::max(params.memory_steps, 0));
  known_.erase(std::remove_if(known_.begin(), known_.end(),
                              [&](const Known& k) { return step_ - k.answered > memory; }),
               known_.end());
  if (!use_answers || frame.ground != GroundColour::kBlack) return d;

  std::sort(heard_.begin(), heard_.end());
  heard_.erase(std::unique(heard_.begin(), heard_.end()), heard_.end());
  auto k = known_.begin();
  for (RobotId id : heard_) {  // both sorted by id
    while (k != known_.end() && k->sender < id) ++k;
    if (k == known_.end()) break;
    if (k->sender != id) continue;
    if (!is_committed) {
      ++d.recruitment_draws;
      if (uniform01(rng) < params.p_recruit) {
        d.recruited = true;
        d.adopted = k->source;
        break;
      }
    } else if ((k->source.position - own.position).norm() > params.same_source_radius_m) {
      ++d.inhibition_draws;
      if (uniform01(rng) < params.p_inhibit) {
        d.inhibited = true;
        break;
      }
    }
  }
  return d;
}

}  // namespace swarm
