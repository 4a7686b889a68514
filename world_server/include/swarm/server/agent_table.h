#pragma once
// The world's table of the agents that drive its robots in a distributed run: joins, the refusal
// of a second claimant, command acceptance, the lockstep deadline, the realtime latest-command
// rule and loss after the lease. DDS-free: the world server's shell only converts samples and
// feeds them here with the time, so every rule is unit-tested without processes.

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "swarm/robot/telemetry.h"
#include "swarm/robot/types.h"

namespace swarm {

/// Who sent a sample, as the shell identifies participants (e.g. a DDS GUID prefix as text).
using ParticipantKey = std::string;

/// An agent asking to drive a robot (ready = false), or confirming an accepted join (true).
struct AgentJoin {
  RobotId robot_id = 0;             ///< the robot it wants to drive
  std::uint64_t agent_session = 0;  ///< random per agent process start
  std::uint32_t pid = 0;            ///< the agent's process id (for messages)
  std::uint32_t attempt = 0;        ///< how many times it asked (for messages)
  bool ready = false;               ///< confirms an accepted join: frames may go
  ParticipantKey participant;       ///< the participant it sent from
};

/// The world's answer to a join request (no answer to a confirmation).
struct JoinAnswer {
  bool reply = false;     ///< a reply is to be sent (false for confirmations)
  bool accepted = false;  ///< the agent drives the robot now
  std::string reason;     ///< why not, when refused
  bool rejoined = false;  ///< accepted for a robot an earlier agent had driven in this run
};

/// Why a command was not taken; the names are summary.json's `rejected_samples` keys.
enum class CommandRejection {
  kWrongSession,     ///< "wrong_session": another world session's command
  kUnknownId,        ///< "unknown_id": no such robot, or not from the agent that joined for it
  kImpostor,         ///< "impostor": the agent's session, but not the participant that joined
  kRobotLost,        ///< "robot_lost": the robot was declared lost
  kStaleTick,        ///< "stale_tick": before the run, a future tick, or an old tick (lockstep)
  kNonFiniteSpeed,   ///< "non_finite_speed": NaN or infinite wheel speed
  kOversizeMessage,  ///< "oversize_message": message longer than the robot's payload
  kDuplicate,        ///< "duplicate": this tick's command is in already
};
/// The `rejected_samples` key of `reason`.
const char* to_string(CommandRejection reason);

/// A command as it arrived, converted from the wire.
struct AgentCommand {
  std::uint64_t world_session = 0;  ///< the session it answers
  std::uint64_t agent_session = 0;  ///< the agent that sent it
  ParticipantKey participant;       ///< the participant whose writer sent it
  ActuatorCommand command;          ///< robot id, tick, wheels, gripper, message
  Telemetry telemetry;              ///< the controller's telemetry after that step
};

/// What the table decided at the end of a tick's command wait.
struct TickCommands {
  /// Per robot: the command to apply this tick, or nullptr (the robot stops). In realtime a
  /// robot's latest command of the session counts, even one answering an earlier tick.
  std::vector<const ActuatorCommand*> commands;
  std::vector<RobotId> missing;  ///< active robots without this tick's command, in id order
  /// Robots declared lost now, with why ("no command from its agent for 2.3 s").
  std::vector<std::pair<RobotId, std::string>> lost;
};

/// Agents of one world session. Times are seconds on one monotonic clock, given by the caller.
class AgentTable {
 public:
  /// `robots` slots; commands longer than `payload_bytes` are refused; `realtime` selects the
  /// latest-command rule; a robot is lost after `lease_s` without a command during the run.
  AgentTable(std::size_t robots, std::uint64_t world_session, int payload_bytes, bool realtime,
             double lease_s);

  /// Handles a join request or confirmation. A request for an unknown id is refused (and
  /// counted as "unknown_id"); one for a robot a live agent of another agent session drives is
  /// refused with that agent's pid in the reason; the same agent asking again is accepted
  /// again; otherwise the agent takes the robot (rejoined when one drove it before), with a
  /// fresh start: nothing of an earlier agent's commands is reused. A confirmation from the
  /// accepted agent makes the robot active.
  JoinAnswer join(const AgentJoin& join);
  /// The participant went away (its lease expired): every live robot it drove is lost, with
  /// why. Returns those robots.
  std::vector<std::pair<RobotId, std::string>> participant_gone(const ParticipantKey& who);
  /// The participants that drive a live robot now.
  std::set<ParticipantKey> live_participants() const;

  /// The run starts (commands are accepted from tick 0 on).
  void start_run();
  /// Tick t opens: its frames went out at `frames_sent_s`. Commands of earlier ticks no longer
  /// count as this tick's.
  void begin_tick(Tick t, double frames_sent_s);
  /// The world itself was stuck for `s` seconds (a step of its own work, not a wait for the
  /// agents): that time does not count towards any robot's loss.
  void world_stalled(double s);
  /// Takes a command (std::nullopt) or says why not (and counts it by reason). Only the
  /// participant that joined for a robot may drive it: a command from any other (e.g. one that
  /// read the sessions off the public join topic) is an impostor's. Resets the robot's silence
  /// clock when taken.
  std::optional<CommandRejection> command(AgentCommand&& command);
  /// Active robots whose command of the current tick is not in yet.
  std::size_t commands_missing() const;
  /// The wait for the current tick's commands is over at `now_s`: the commands to apply, the
  /// missing ones (each counted in missed_commands()), and robots lost because the world has
  /// waited for their commands in vain for longer than the lease since the frames of the first
  /// tick they missed. Tick 0 never counts towards loss (its deadline covers cold starts).
  TickCommands end_wait(double now_s);

  /// The robot's agent joined, is live and confirmed: it gets frames and is waited for.
  bool active(RobotId r) const;
  /// Number of active robots.
  std::size_t active_count() const;
  /// Ids of the robots that are not active, in id order.
  std::vector<RobotId> inactive() const;
  /// The latest telemetry of robot r (default until its first command).
  const Telemetry& telemetry(RobotId r) const;
  /// Every robot's latest telemetry, by id.
  const std::vector<Telemetry>& telemetry() const { return telemetry_; }
  /// Sets every robot's telemetry before its first command (e.g. the controllers' telemetry
  /// right after init, as in process); `telemetry` has one entry per robot.
  void set_telemetry(std::vector<Telemetry> telemetry) { telemetry_ = std::move(telemetry); }

  /// Samples refused so far, by reason (`rejected_samples`); the shell may add its own reasons.
  std::map<std::string, std::uint64_t>& rejected() { return rejected_; }
  /// The same, read-only.
  const std::map<std::string, std::uint64_t>& rejected() const { return rejected_; }
  /// Robots declared lost in this session, in the order they were lost, each once.
  const std::vector<RobotId>& robots_lost() const { return robots_lost_; }
  /// Robots taken up again by a new agent during this session, in that order, each once.
  const std::vector<RobotId>& robots_rejoined() const { return robots_rejoined_; }
  /// Commands of active robots missing at the end of a wait, summed over ticks.
  std::uint64_t missed_commands() const { return missed_commands_; }

 private:
  struct Slot {
    bool joined = false;  // an agent was accepted for this id in this session
    bool live = false;    // that agent is alive (not lost)
    bool ready = false;   // that agent confirmed: frames may go
    std::uint64_t agent_session = 0;
    std::uint32_t pid = 0;
    ParticipantKey participant;
    std::optional<double> silent_since_s;  // since when the world waits for it in vain
    bool has_command = false;   // command holds a command of this agent
    bool this_tick = false;     // command answers the current tick
    ActuatorCommand command;
  };
  void lose(RobotId r, const std::string& why, std::vector<std::pair<RobotId, std::string>>& out);

  std::uint64_t world_session_;
  int payload_bytes_;
  bool realtime_;
  double lease_s_;
  bool running_ = false;
  Tick tick_ = 0;
  double frames_sent_s_ = 0.0;
  std::vector<Slot> slots_;
  std::vector<Telemetry> telemetry_;
  std::map<std::string, std::uint64_t> rejected_;
  std::vector<RobotId> robots_lost_;
  std::vector<RobotId> robots_rejoined_;
  std::uint64_t missed_commands_ = 0;
};

}  // namespace swarm
