#include "swarm/control/nest_interactions.h"

#include <algorithm>
#include <stdexcept>

#include "swarm/control/odometry.h"

namespace swarm {

bool parse_nest_interaction(const std::string& value, const std::string& who) {
  if (value == "per_visit") return true;
  if (value == "per_message") return false;
  throw std::invalid_argument(who + "nest_interaction must be per_visit or per_message");
}

void NestInteractions::reset() {
  known_.clear();
  heard_.clear();
  step_ = 0;
  was_committed_ = false;
  visit_.clear();
  last_nest_step_ = 0;
}

void NestInteractions::begin_visit() {
  visit_.clear();
  last_nest_step_ = 0;
}

NestDecision NestInteractions::dwell(bool is_committed, const Belief& own,
                                     const NestInteractionParams& params, Rng& rng) {
  NestDecision d;
  if (!(uniform01(rng) < params.p_leave)) return d;
  d.dwell_over = true;
  // The messages of the last step in the nest, else those of the last fallback_steps steps.
  const auto window = static_cast<std::uint64_t>(std::max(params.fallback_steps, 0));
  std::vector<const Heard*> pool;
  for (const Heard& h : visit_) {
    if (h.step == last_nest_step_) pool.push_back(&h);
  }
  if (pool.empty()) {
    for (const Heard& h : visit_) {
      if (step_ - h.step < window) pool.push_back(&h);
    }
  }
  visit_.clear();
  d.messages = static_cast<int>(pool.size());
  if (pool.empty()) return d;
  std::size_t k = 0;
  if (pool.size() > 1) {
    k = static_cast<std::size_t>(uniform01(rng) * static_cast<double>(pool.size()));
    if (k >= pool.size()) k = pool.size() - 1;
  }
  const Belief& source = pool[k]->source;
  if (!is_committed) {
    d.recruitment_draws = 1;
    if (uniform01(rng) < params.p_recruit) {
      d.recruited = true;
      d.adopted = source;
    }
  } else if ((source.position - own.position).norm() > params.same_source_radius_m) {
    d.inhibition_draws = 1;
    d.inhibited = uniform01(rng) < params.p_inhibit;
  }
  return d;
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
  if (params.per_visit) {  // forget what is neither of the last nest step nor of the window
    const auto window = static_cast<std::uint64_t>(std::max(params.fallback_steps, 0));
    visit_.erase(std::remove_if(visit_.begin(), visit_.end(),
                                [&](const Heard& h) {
                                  return h.step != last_nest_step_ && step_ - h.step >= window;
                                }),
                 visit_.end());
  }
  if (!use_answers || frame.ground != GroundColour::kBlack) return d;

  std::sort(heard_.begin(), heard_.end());
  heard_.erase(std::unique(heard_.begin(), heard_.end()), heard_.end());
  auto k = known_.begin();
  if (params.per_visit) {
    // Keep this step's messages of committed neighbours for the dwell's end (file comment).
    for (RobotId id : heard_) {
      while (k != known_.end() && k->sender < id) ++k;
      if (k == known_.end()) break;
      if (k->sender == id) visit_.push_back(Heard{step_, k->source});
    }
    last_nest_step_ = step_;  // none this step: dwell() falls back to the window
    return d;
  }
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
