#include "swarm/server/agent_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

namespace swarm {

const char* to_string(CommandRejection reason) {
  switch (reason) {
    case CommandRejection::kWrongSession: return "wrong_session";
    case CommandRejection::kUnknownId: return "unknown_id";
    case CommandRejection::kImpostor: return "impostor";
    case CommandRejection::kRobotLost: return "robot_lost";
    case CommandRejection::kStaleTick: return "stale_tick";
    case CommandRejection::kNonFiniteSpeed: return "non_finite_speed";
    case CommandRejection::kOversizeMessage: return "oversize_message";
    case CommandRejection::kDuplicate: return "duplicate";
  }
  return "unknown";
}

AgentTable::AgentTable(std::size_t robots, std::uint64_t world_session, int payload_bytes,
                       bool realtime, double lease_s)
    : world_session_(world_session),
      payload_bytes_(payload_bytes),
      realtime_(realtime),
      lease_s_(lease_s),
      slots_(robots),
      telemetry_(robots) {}

JoinAnswer AgentTable::join(const AgentJoin& join) {
  JoinAnswer answer;
  const std::size_t n = slots_.size();
  const RobotId id = join.robot_id;
  if (join.ready) {
    // A confirmation counts only from the live agent that was accepted; it gets no reply.
    if (id < n && slots_[id].live && slots_[id].agent_session == join.agent_session) {
      slots_[id].ready = true;
    }
    return answer;
  }
  answer.reply = true;
  if (id >= n) {
    answer.reason = "robot id " + std::to_string(id) + " is not in this run (ids 0.." +
                    std::to_string(n - 1) + ")";
    ++rejected_["unknown_id"];
    return answer;
  }
  Slot& slot = slots_[id];
  if (slot.live && slot.agent_session != join.agent_session) {
    answer.reason = "robot " + std::to_string(id) + " is already driven by a live agent (pid " +
                    std::to_string(slot.pid) + ")";
    return answer;
  }
  answer.accepted = true;
  if (slot.live) return answer;  // the same live agent asking again: its reply was late
  answer.rejoined = slot.joined;
  if (answer.rejoined &&
      std::find(robots_rejoined_.begin(), robots_rejoined_.end(), id) == robots_rejoined_.end()) {
    robots_rejoined_.push_back(id);
  }
  // A fresh start: nothing of an earlier agent (its commands, its silence clock) is kept.
  slot = Slot{};
  slot.joined = true;
  slot.live = true;
  slot.agent_session = join.agent_session;
  slot.pid = join.pid;
  slot.participant = join.participant;
  return answer;
}

std::vector<std::pair<RobotId, std::string>> AgentTable::participant_gone(
    const ParticipantKey& who) {
  std::vector<std::pair<RobotId, std::string>> lost;
  for (std::size_t r = 0; r < slots_.size(); ++r) {
    if (slots_[r].live && slots_[r].participant == who) {
      lose(static_cast<RobotId>(r), "its participant's lease expired", lost);
    }
  }
  return lost;
}

std::set<ParticipantKey> AgentTable::live_participants() const {
  std::set<ParticipantKey> out;
  for (const Slot& slot : slots_) {
    if (slot.live) out.insert(slot.participant);
  }
  return out;
}

void AgentTable::start_run() { running_ = true; }

void AgentTable::begin_tick(Tick t, double frames_sent_s) {
  tick_ = t;
  frames_sent_s_ = frames_sent_s;
  for (Slot& slot : slots_) slot.this_tick = false;
}

void AgentTable::world_stalled(double s) {
  frames_sent_s_ += s;  // the current tick's frames, if the stall came before they went out
  for (Slot& slot : slots_) {
    if (slot.silent_since_s) *slot.silent_since_s += s;
  }
}

std::optional<CommandRejection> AgentTable::command(AgentCommand&& command) {
  const auto reject = [this](CommandRejection reason) {
    ++rejected_[to_string(reason)];
    return std::optional<CommandRejection>(reason);
  };
  const ActuatorCommand& c = command.command;
  const RobotId id = c.robot_id;
  if (command.world_session != world_session_) return reject(CommandRejection::kWrongSession);
  if (id >= slots_.size() || !slots_[id].joined ||
      slots_[id].agent_session != command.agent_session) {
    return reject(CommandRejection::kUnknownId);
  }
  Slot& slot = slots_[id];
  if (command.participant != slot.participant) return reject(CommandRejection::kImpostor);
  if (!slot.live) return reject(CommandRejection::kRobotLost);
  if (!running_ || c.tick > tick_) return reject(CommandRejection::kStaleTick);
  // Lockstep takes only this tick's command; realtime the latest one.
  if (c.tick < tick_ && !(realtime_ && (!slot.has_command || c.tick > slot.command.tick))) {
    return reject(CommandRejection::kStaleTick);
  }
  if (!std::isfinite(c.left_mps) || !std::isfinite(c.right_mps)) {
    return reject(CommandRejection::kNonFiniteSpeed);
  }
  if (static_cast<long long>(c.message.size()) > payload_bytes_) {
    return reject(CommandRejection::kOversizeMessage);
  }
  if (slot.this_tick) return reject(CommandRejection::kDuplicate);
  slot.silent_since_s.reset();
  slot.this_tick = c.tick == tick_;
  slot.has_command = true;
  slot.command = std::move(command.command);
  telemetry_[id] = std::move(command.telemetry);
  return std::nullopt;
}

std::size_t AgentTable::commands_missing() const {
  std::size_t missing = 0;
  for (std::size_t r = 0; r < slots_.size(); ++r) {
    missing += active(static_cast<RobotId>(r)) && !slots_[r].this_tick;
  }
  return missing;
}

TickCommands AgentTable::end_wait(double now_s) {
  TickCommands out;
  out.commands.assign(slots_.size(), nullptr);
  for (std::size_t r = 0; r < slots_.size(); ++r) {
    const RobotId id = static_cast<RobotId>(r);
    Slot& slot = slots_[r];
    const bool is_active = active(id);
    // Realtime uses each robot's latest command, even one answering an earlier tick.
    const bool latest = realtime_ && is_active && slot.has_command;
    if (slot.this_tick || latest) out.commands[r] = &slot.command;
    if (!is_active || slot.this_tick) continue;
    ++missed_commands_;
    out.missing.push_back(id);
    // Lost once the world has waited in vain for the lease since the frames of the first tick
    // the robot missed. Tick 0 does not count: its deadline allows for cold starts.
    if (tick_ == 0) continue;
    if (!slot.silent_since_s) slot.silent_since_s = frames_sent_s_;
    const double silent_s = now_s - *slot.silent_since_s;
    if (silent_s > lease_s_) {
      char why[64];
      std::snprintf(why, sizeof why, "no command from its agent for %.1f s", silent_s);
      lose(id, why, out.lost);
    }
  }
  return out;
}

bool AgentTable::active(RobotId r) const {
  return r < slots_.size() && slots_[r].live && slots_[r].ready;
}

std::size_t AgentTable::active_count() const {
  std::size_t count = 0;
  for (std::size_t r = 0; r < slots_.size(); ++r) count += active(static_cast<RobotId>(r));
  return count;
}

std::vector<RobotId> AgentTable::inactive() const {
  std::vector<RobotId> ids;
  for (std::size_t r = 0; r < slots_.size(); ++r) {
    if (!active(static_cast<RobotId>(r))) ids.push_back(static_cast<RobotId>(r));
  }
  return ids;
}

const Telemetry& AgentTable::telemetry(RobotId r) const { return telemetry_.at(r); }

void AgentTable::lose(RobotId r, const std::string& why,
                      std::vector<std::pair<RobotId, std::string>>& out) {
  slots_[r].live = false;
  if (std::find(robots_lost_.begin(), robots_lost_.end(), r) == robots_lost_.end()) {
    robots_lost_.push_back(r);
  }
  out.emplace_back(r, why);
}

}  // namespace swarm
