// world_server: the DDS shell around the world core. Loads a scenario, waits for its agents
// and the comm bridge, runs the tick loop of the design in lockstep (or realtime) and writes the
// same run directory as `swarm run`. Every line that decides behaviour is in the cores.

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "swarm/idl/cli.h"
#include "swarm/idl/join_timeout.h"
#include "swarm/idl/kept_segments.h"
#include "swarm/idl/convert.h"
#include "swarm/idl/participant.h"
#include "swarm/world/run_output.h"
#include "swarm/world/scenario.h"
#include "swarm/world/simulation.h"
#include "swarm/world/world.h"
#include "swarm_typesPubSubTypes.h"

namespace {

using namespace swarm;
using Clock = std::chrono::steady_clock;
namespace dds = idl::dds;
namespace rtps = eprosima::fastrtps::rtps;

constexpr int kExitScenarioError = 2;
constexpr int kExitAgentsMissing = 3;
constexpr double kFirstTickDeadline_s = 10.0;  // lockstep deadline of tick 0

std::atomic<bool> g_stop{false};

// What one robot slot knows about the agent driving it.
struct Slot {
  bool joined = false;          // an agent was accepted for this id
  bool live = false;            // that agent is alive (not lost)
  bool ready = false;           // that agent confirmed it has its controller: frames may go
  std::uint64_t agent_session = 0;
  std::uint32_t pid = 0;
  rtps::GuidPrefix_t prefix;    // the agent's participant, for liveness
  // Since when the world has waited for a command of this robot in vain (while running).
  std::optional<std::chrono::steady_clock::time_point> silent_since;
};

// Samples arriving on Fast DDS threads, handed to the tick loop.
struct Inbox {
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<std::pair<swarm_dds::ActuatorCommand, rtps::GuidPrefix_t>> commands;
  std::deque<std::pair<swarm_dds::JoinRequest, rtps::GuidPrefix_t>> joins;
  std::deque<swarm_dds::CommDeliveries> deliveries;
  std::vector<rtps::GuidPrefix_t> dropped;  // participants whose lease expired
  // The tick loop is woken once this many commands are queued (not by every command: each
  // wake-up is a context switch, and those are most of a tick's cost).
  std::size_t commands_wanted = 1;
};

template <typename Sample>
class QueueListener : public dds::DataReaderListener {
 public:
  // Queues the sample (inbox locked); true if the tick loop should be woken for it.
  using Push = std::function<bool(Sample&&, const rtps::GuidPrefix_t&)>;
  QueueListener(Inbox& inbox, Push push) : inbox_(inbox), push_(std::move(push)) {}
  void on_data_available(dds::DataReader* reader) override {
    Sample sample;
    dds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      bool wake = false;
      {
        std::lock_guard<std::mutex> lock(inbox_.mutex);
        wake = push_(std::move(sample), info.sample_identity.writer_guid().guidPrefix);
      }
      if (wake) inbox_.changed.notify_all();
    }
  }

 private:
  Inbox& inbox_;
  Push push_;
};

class WorldParticipantListener : public idl::LoggingParticipantListener {
 public:
  explicit WorldParticipantListener(Inbox& inbox)
      : LoggingParticipantListener("world_server"), inbox_(inbox) {}
  void on_participant_discovery(dds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    using S = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    spdlog::debug("participant {} status {}", info.info.m_participantName.to_string(),
                  static_cast<int>(info.status));
    if (info.status == S::DROPPED_PARTICIPANT || info.status == S::REMOVED_PARTICIPANT) {
      {
        std::lock_guard<std::mutex> lock(inbox_.mutex);
        inbox_.dropped.push_back(info.info.m_guid.guidPrefix);
      }
      inbox_.changed.notify_all();
    }
  }

 private:
  Inbox& inbox_;
};

struct Options {
  std::string scenario;
  std::vector<std::string> sets;
  std::optional<std::uint64_t> seed;
  std::string out;
  std::optional<double> join_timeout_s;  // unset: idl::default_join_timeout_s()
  std::string log_file;
  idl::DdsOptions dds;
};

class DistributedWorld {
 public:
  DistributedWorld(const Scenario& scenario, const Options& options)
      : scenario_(scenario),
        options_(options),
        world_(scenario),
        n_(world_.robot_count()),
        participant_listener_(inbox_),
        command_listener_(inbox_,
                          [this](swarm_dds::ActuatorCommand&& c, const rtps::GuidPrefix_t& p) {
                            inbox_.commands.emplace_back(std::move(c), p);
                            return inbox_.commands.size() >= inbox_.commands_wanted;
                          }),
        join_listener_(inbox_, [this](swarm_dds::JoinRequest&& j, const rtps::GuidPrefix_t& p) {
          inbox_.joins.emplace_back(std::move(j), p);
          return true;
        }),
        delivery_listener_(inbox_,
                           [this](swarm_dds::CommDeliveries&& d, const rtps::GuidPrefix_t&) {
                             inbox_.deliveries.push_back(std::move(d));
                             return true;
                           }),
        discovery_(server_options(options.dds), "world_server_discovery", &participant_listener_),
        node_(client_options(options.dds), "world_server", &node_listener_) {
    std::random_device rd;
    session_ = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
               static_cast<std::uint64_t>(getpid());
    slots_.resize(n_);
    telemetry_.resize(n_);
    commands_.resize(n_);
    have_command_.assign(n_, false);
    has_any_command_.assign(n_, false);
    command_tick_.assign(n_, 0);
    oracle_ = needs_true_pose(scenario_);

    config_writer_ = node_.writer(node_.topic<swarm_dds::RunConfigPubSubType>(idl::topics::kRunConfig),
                                  idl::state_writer_qos());
    status_writer_ = node_.writer(node_.topic<swarm_dds::RunStatusPubSubType>(idl::topics::kRunStatus),
                                  idl::state_writer_qos());
    auto reply_qos = idl::state_writer_qos();
    reply_writer_ = node_.writer(node_.topic<swarm_dds::JoinReplyPubSubType>(idl::topics::kJoinReply),
                                 reply_qos);
    world_state_writer_ = node_.writer(
        node_.topic<swarm_dds::WorldStatePubSubType>(idl::topics::kWorldState), node_.stream_writer_qos(2));
    for (std::size_t r = 0; r < n_; ++r) {
      frame_writers_.push_back(node_.writer(
          node_.topic<swarm_dds::SensorFramePubSubType>(idl::topics::frame(static_cast<std::uint32_t>(r))),
          node_.stream_writer_qos(2)));
    }
    auto join_qos = idl::state_reader_qos(4);
    node_.reader(node_.topic<swarm_dds::JoinRequestPubSubType>(idl::topics::kJoinRequest), join_qos,
                 &join_listener_);
    command_reader_ = node_.reader(node_.topic<swarm_dds::ActuatorCommandPubSubType>(idl::topics::kCommand),
                                   node_.stream_reader_qos(4), &command_listener_);
    delivery_reader_ = node_.reader(
        node_.topic<swarm_dds::CommDeliveriesPubSubType>(idl::topics::kDeliveries), node_.stream_reader_qos(4),
        &delivery_listener_);

    swarm_dds::RunConfig config;
    idl::to_dds(controller_context(scenario_, 0), scenario_.controller.name,
                static_cast<std::uint32_t>(n_), oracle_, scenario_.comm, session_, config);
    config_writer_->write(&config);
    spdlog::info("world session {:016x}: {} robots, controller {}, domain {}", session_, n_,
                 scenario_.controller.name, options_.dds.domain_id);
  }

  int run() {
    const auto start = Clock::now();
    RunRecorder recorder(scenario_, options_.out, false);
    publish_status(0);
    if (!wait_for_participants()) return kExitAgentsMissing;
    phase_ = 1;
    const auto first_tick = Clock::now();
    spdlog::info("all {} agents joined in {:.2f} s; running", n_,
                 std::chrono::duration<double>(first_tick - start).count());
    publish_status(0);

    for (std::size_t r = 0; r < n_; ++r) telemetry_[r] = Telemetry{};
    recorder.observe(world_, CommStats{}, telemetry_);
    Deliveries deliveries;
    deliveries.inbox.resize(n_);
    const Tick total = scenario_.ticks();
    const bool realtime = scenario_.clock.mode == "realtime";
    const auto period = std::chrono::duration<double>(scenario_.dt_s / scenario_.clock.speed);
    auto next_step = Clock::now();
    std::vector<const ActuatorCommand*> command_ptrs(n_);
    SensorFrame frame;
    swarm_dds::SensorFrame frame_sample;

    for (Tick t = 0; t < total && !g_stop; ++t) {
      tick_ = t;
      handle_events();
      // 1. Frames of tick t for every live robot, with the deliveries of tick t-1.
      std::fill(have_command_.begin(), have_command_.end(), false);
      const auto frames_sent = Clock::now();
      for (std::size_t r = 0; r < n_; ++r) {
        if (!active(r)) continue;
        world_.sense(static_cast<RobotId>(r), frame);
        frame.messages = std::move(deliveries.inbox[r]);
        frame.has_true_pose = oracle_;
        if (oracle_) frame.true_pose = world_.poses()[r];
        idl::to_dds(frame, session_, frame_sample);
        frame_writers_[r]->write(&frame_sample);
      }
      // 2. Commands of tick t: every live agent's, until the deadline (lockstep) or the period.
      // The first tick may wait longer: N processes answering their first frame at once start
      // cold (page faults, lazy set-up) and must not be counted as missing.
      const double wait_s = t == 0 ? std::max(scenario_.clock.step_deadline_s, kFirstTickDeadline_s)
                                   : scenario_.clock.step_deadline_s;
      const auto deadline =
          realtime ? next_step + std::chrono::duration_cast<Clock::duration>(period)
                   : Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                        std::chrono::duration<double>(wait_s));
      // Lockstep wakes up when every command can be in; realtime only at the period's end.
      wait_until(
          deadline, [&] { return !realtime && commands_missing() == 0; },
          [&] { return realtime ? SIZE_MAX : std::max<std::size_t>(1, commands_missing()); });
      std::string missing;
      for (std::size_t r = 0; r < n_; ++r) {
        // Realtime uses each robot's latest command, even one answering an earlier tick.
        const bool latest = realtime && active(r) && has_any_command_[r];
        command_ptrs[r] = have_command_[r] || latest ? &commands_[r] : nullptr;
        if (active(r) && !have_command_[r]) {
          ++missed_commands_;
          missing += (missing.empty() ? "" : " ") + std::to_string(r);
          check_silence(r, t, frames_sent);
        }
      }
      if (!missing.empty()) spdlog::info("tick {}: no command from robot(s) {}", t, missing);
      // 3. The tick's broadcasts and true poses go to the bridge; 4. actuate and step meanwhile.
      const std::vector<CommRobot> comm = world_.comm_robots(command_ptrs);
      swarm_dds::WorldState state;
      idl::to_dds(comm, world_.occluding_walls(), session_, t, state);
      world_state_writer_->write(&state);
      world_.apply(command_ptrs);
      world_.step();
      const auto delivery_deadline =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(scenario_.clock.step_deadline_s));
      deliveries = Deliveries{};
      deliveries.inbox.resize(n_);
      if (!bridge_present() ||
          !wait_until(delivery_deadline, [&] { return take_deliveries(t, deliveries); })) {
        ++ticks_without_deliveries_;
      }
      recorder.observe(world_, deliveries.stats, telemetry_);
      // Every 10 ticks, and at least twice a second: agents and bridge take a silent world for
      // a dead one.
      if ((t + 1) % 10 == 0 || t + 1 == total || Clock::now() - last_status_ > std::chrono::milliseconds(500)) {
        publish_status(t + 1);
      }
      if (realtime) {
        next_step += std::chrono::duration_cast<Clock::duration>(period);
        std::this_thread::sleep_until(next_step);
      }
    }
    phase_ = 2;
    publish_status(world_.tick());
    const double wall = std::chrono::duration<double>(Clock::now() - start).count();
    RunFaults faults;
    faults.rejected_samples = rejected_;
    faults.robots_lost = robots_lost_;
    faults.missed_commands = missed_commands_;
    faults.ticks_without_deliveries = ticks_without_deliveries_;
    const nlohmann::json extra = {
        {"threads", 1},
        {"time_to_first_tick_s", std::chrono::duration<double>(first_tick - start).count()}};
    const nlohmann::json summary = recorder.finish(wall, world_, telemetry_, faults, extra);
    spdlog::info("finished {} ticks in {:.2f} s; trajectory_hash {}", world_.tick(), wall,
                 summary["trajectory_hash"].get<std::string>());
    // Give agents a moment to see the finished status before the participant goes away.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return g_stop ? 130 : 0;
  }

 private:
  static idl::DdsOptions server_options(idl::DdsOptions o) {
    o.discovery_server = true;
    o.participant_id = idl::kDiscoveryParticipantId;
    o.lease_s = std::max(o.lease_s, idl::kLongLeaseS);
    return o;
  }
  static idl::DdsOptions client_options(idl::DdsOptions o) {
    o.discovery_server = false;
    o.participant_id = idl::kWorldParticipantId;
    o.lease_s = std::max(o.lease_s, idl::kLongLeaseS);
    return o;
  }

  // Waits until `done()` (checked after each event) or the deadline; false on timeout. Queued
  // commands wake the loop only once `commands_wanted()` of them are in.
  template <typename F, typename W = std::size_t (*)()>
  bool wait_until(Clock::time_point deadline, F&& done, W&& commands_wanted = [] { return std::size_t{1}; }) {
    for (;;) {
      handle_events();
      if (done()) return true;
      if (Clock::now() >= deadline || g_stop) return false;
      const std::size_t wanted = commands_wanted();
      std::unique_lock<std::mutex> lock(inbox_.mutex);
      inbox_.commands_wanted = wanted;
      if (inbox_.commands.size() < wanted && inbox_.joins.empty() &&
          inbox_.deliveries.empty() && inbox_.dropped.empty()) {
        inbox_.changed.wait_until(lock, std::min(deadline, Clock::now() + std::chrono::milliseconds(50)));
      }
      inbox_.commands_wanted = 1;
    }
  }

  // A robot whose agent is alive and ready gets frames and is waited for.
  bool active(std::size_t r) const { return slots_[r].live && slots_[r].ready; }

  std::size_t commands_missing() const {
    std::size_t missing = 0;
    for (std::size_t r = 0; r < n_; ++r) missing += active(r) && !have_command_[r];
    return missing;
  }

  bool bridge_present() {
    dds::SubscriptionMatchedStatus s;
    delivery_reader_->get_subscription_matched_status(s);
    return s.current_count > 0;
  }

  // Moves the deliveries of tick t into `out`; older ones are discarded.
  bool take_deliveries(Tick t, Deliveries& out) {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    while (!inbox_.deliveries.empty()) {
      swarm_dds::CommDeliveries d = std::move(inbox_.deliveries.front());
      inbox_.deliveries.pop_front();
      if (d.world_session() != session_) {
        reject("wrong_session");
        continue;
      }
      if (d.tick() == t) {
        out = idl::from_dds(d, n_);
        return true;
      }
      if (d.tick() > t) reject("future_tick");
    }
    return false;
  }

  void reject(const std::string& reason) {
    rejected_[reason] = rejected_.value(reason, 0) + 1;
    spdlog::debug("rejected sample: {}", reason);
  }

  // Applies joins, drops and commands that arrived; called by the tick loop only.
  void handle_events() {
    std::deque<std::pair<swarm_dds::JoinRequest, rtps::GuidPrefix_t>> joins;
    std::deque<std::pair<swarm_dds::ActuatorCommand, rtps::GuidPrefix_t>> commands;
    std::vector<rtps::GuidPrefix_t> dropped;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      joins.swap(inbox_.joins);
      commands.swap(inbox_.commands);
      dropped.swap(inbox_.dropped);
    }
    for (const auto& prefix : dropped) {
      for (std::size_t r = 0; r < n_; ++r) {
        if (slots_[r].live && slots_[r].prefix == prefix) mark_lost(r, "its participant's lease expired");
      }
    }
    for (auto& [join, prefix] : joins) handle_join(join, prefix);
    for (auto& [sample, prefix] : commands) handle_command(sample);
  }

  // Robot r's command of tick t is missing: it is lost once the world has waited for its
  // commands in vain for the lease (--lease, 2 s) since the frame of the first tick it missed.
  // This, not the agent's participant lease, is how a killed agent is lost within 2 s during
  // a run: agents announce a long lease (idl::kLongLeaseS), because a discovery server busy with
  // hundreds of joining agents missed their 2 s lease announcements and dropped them by the
  // hundred. Tick 0 does not count: its deadline allows for cold starts.
  void check_silence(std::size_t r, Tick t, Clock::time_point frame_sent) {
    if (t == 0) return;
    Slot& slot = slots_[r];
    if (!slot.silent_since) slot.silent_since = frame_sent;
    const double silent_s = std::chrono::duration<double>(Clock::now() - *slot.silent_since).count();
    if (silent_s > options_.dds.lease_s) {
      char why[64];
      std::snprintf(why, sizeof why, "no command from its agent for %.1f s", silent_s);
      mark_lost(r, why);
    }
  }

  void mark_lost(std::size_t r, const std::string& why) {
    slots_[r].live = false;
    if (std::find(robots_lost_.begin(), robots_lost_.end(), r) == robots_lost_.end()) {
      robots_lost_.push_back(static_cast<RobotId>(r));
    }
    spdlog::warn("robot {} lost at tick {}: {}; its body stays, wheels stopped", r, tick_, why);
  }

  void handle_join(const swarm_dds::JoinRequest& join, const rtps::GuidPrefix_t& prefix) {
    swarm_dds::JoinReply reply;
    reply.robot_id(join.robot_id());
    reply.agent_session(join.agent_session());
    reply.world_session(session_);
    const std::uint32_t id = join.robot_id();
    if (join.ready()) {
      if (id < n_ && slots_[id].live && slots_[id].agent_session == join.agent_session()) {
        slots_[id].ready = true;
      }
      return;
    }
    if (id >= n_) {
      reply.accepted(false);
      reply.reason("robot id " + std::to_string(id) + " is not in this run (ids 0.." +
                   std::to_string(n_ - 1) + ")");
      reject("unknown_id");
    } else if (slots_[id].live && slots_[id].agent_session != join.agent_session()) {
      reply.accepted(false);
      reply.reason("robot " + std::to_string(id) + " is already driven by a live agent (pid " +
                   std::to_string(slots_[id].pid) + ")");
      spdlog::warn("refused a second agent (pid {}) for live robot {}", join.pid(), id);
    } else if (slots_[id].live) {
      reply.accepted(true);  // the same live agent asking again: its reply was late
    } else {
      const bool rejoin = slots_[id].joined;
      slots_[id] = Slot{true, true, false, join.agent_session(), join.pid(), prefix, std::nullopt};
      has_any_command_[id] = false;  // a fresh controller: nothing of the old one is reused
      reply.accepted(true);
      spdlog::info("robot {} {} (agent pid {}, attempt {})", id, rejoin ? "rejoined" : "joined",
                   join.pid(), join.attempt());
    }
    reply_writer_->write(&reply);
  }

  void handle_command(const swarm_dds::ActuatorCommand& sample) {
    const std::uint32_t id = sample.robot_id();
    if (sample.world_session() != session_) return reject("wrong_session");
    if (id >= n_ || !slots_[id].joined || slots_[id].agent_session != sample.agent_session()) {
      return reject("unknown_id");
    }
    if (!slots_[id].live) return reject("robot_lost");
    const bool realtime = scenario_.clock.mode == "realtime";
    if (phase_ != 1 || sample.tick() > tick_) return reject("stale_tick");
    if (sample.tick() < tick_ && !(realtime && (!has_any_command_[id] || sample.tick() > command_tick_[id]))) {
      return reject("stale_tick");  // lockstep takes only this tick's command; realtime the latest
    }
    if (!std::isfinite(sample.left_mps()) || !std::isfinite(sample.right_mps())) {
      return reject("non_finite_speed");
    }
    if (static_cast<int>(sample.message().size()) > scenario_.robots.spec.payload_bytes) {
      return reject("oversize_message");
    }
    if (have_command_[id]) return reject("duplicate");  // this tick's command is in already
    slots_[id].silent_since.reset();
    commands_[id] = idl::from_dds(sample, telemetry_[id]);
    command_tick_[id] = sample.tick();
    has_any_command_[id] = true;
    have_command_[id] = sample.tick() == tick_;
  }

  bool wait_for_participants() {
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(*options_.join_timeout_s));
    auto last_report = Clock::now();
    auto ready = [&] {
      std::size_t joined = 0;
      for (std::size_t r = 0; r < n_; ++r) joined += active(r);
      joined_ = joined;
      if (Clock::now() - last_report > std::chrono::seconds(1)) {
        last_report = Clock::now();
        publish_status(0);
        dds::PublicationMatchedStatus cfg, reply;
        config_writer_->get_publication_matched_status(cfg);
        reply_writer_->get_publication_matched_status(reply);
        dds::SubscriptionMatchedStatus cmd;
        command_reader_->get_subscription_matched_status(cmd);
        spdlog::info("waiting: {} of {} agents joined; matched: {} config readers, {} reply "
                     "readers, {} command writers", joined, n_, cfg.current_count,
                     reply.current_count, cmd.current_count);
      }
      if (joined < n_) return false;
      // Every agent's frame reader and command writer must be matched before tick 0, or the
      // first samples of a volatile stream could be lost.
      for (auto* w : frame_writers_) {
        dds::PublicationMatchedStatus s;
        w->get_publication_matched_status(s);
        if (s.current_count < 1) return false;
      }
      dds::SubscriptionMatchedStatus cs;
      command_reader_->get_subscription_matched_status(cs);
      if (cs.current_count < static_cast<int>(n_)) return false;
      return true;
    };
    if (!wait_until(deadline, ready)) {
      std::string missing;
      int shown = 0;
      for (std::size_t r = 0; r < n_ && shown < 20; ++r) {
        if (!active(r)) {
          missing += (missing.empty() ? "" : ", ") + std::to_string(r);
          ++shown;
        }
      }
      spdlog::error("only {} of {} agents joined within {:.0f} s{}{}", joined_, n_,
                    *options_.join_timeout_s, missing.empty() ? "" : "; missing ids: ", missing);
      return false;
    }
    // The bridge: wait for it within the same timeout, run without it if it does not come.
    const bool bridge = wait_until(deadline, [&] {
      dds::PublicationMatchedStatus s;
      world_state_writer_->get_publication_matched_status(s);
      return s.current_count > 0 && bridge_present();
    });
    if (!bridge) spdlog::warn("no comm bridge: running without message deliveries");
    return true;
  }

  void publish_status(Tick tick) {
    last_status_ = Clock::now();
    swarm_dds::RunStatus s;
    s.world_session(session_);
    s.tick(tick);
    s.ticks_total(scenario_.ticks());
    s.phase(static_cast<std::uint8_t>(phase_));
    s.robots_joined(static_cast<std::uint32_t>(joined_));
    s.robots_expected(static_cast<std::uint32_t>(n_));
    status_writer_->write(&s);
    if (!options_.out.empty()) {
      const std::string path = options_.out + "/status.json";
      std::ofstream(path + ".tmp") << nlohmann::json{{"phase", phase_ == 0   ? "waiting"
                                                               : phase_ == 1 ? "running"
                                                                             : "finished"},
                                                     {"tick", tick},
                                                     {"ticks_total", scenario_.ticks()},
                                                     {"robots_joined", joined_},
                                                     {"robots_expected", n_}}
                                          .dump();
      std::rename((path + ".tmp").c_str(), path.c_str());
    }
  }

  const Scenario& scenario_;
  const Options& options_;
  World world_;
  std::size_t n_;
  Inbox inbox_;
  // Listeners outlive the participant (declared before it, destroyed after it).
  WorldParticipantListener participant_listener_;
  QueueListener<swarm_dds::ActuatorCommand> command_listener_;
  QueueListener<swarm_dds::JoinRequest> join_listener_;
  QueueListener<swarm_dds::CommDeliveries> delivery_listener_;
  idl::LoggingParticipantListener node_listener_{"world_server"};
  // The discovery server: a participant of its own with the well-known GUID prefix, so that the
  // world's endpoints live on a participant with an ordinary prefix, which tells the others it
  // is on their host (the first bytes of a prefix are the host id) and lets them use shared
  // memory; with the server's prefix every sample went over UDP loopback.
  idl::DdsNode discovery_;
  idl::DdsNode node_;
  dds::DataWriter* config_writer_ = nullptr;
  dds::DataWriter* status_writer_ = nullptr;
  dds::DataWriter* reply_writer_ = nullptr;
  dds::DataWriter* world_state_writer_ = nullptr;
  std::vector<dds::DataWriter*> frame_writers_;
  dds::DataReader* command_reader_ = nullptr;
  dds::DataReader* delivery_reader_ = nullptr;

  std::uint64_t session_ = 0;
  bool oracle_ = false;
  int phase_ = 0;
  Tick tick_ = 0;
  std::size_t joined_ = 0;
  Clock::time_point last_status_{};
  std::vector<Slot> slots_;
  std::vector<ActuatorCommand> commands_;
  std::vector<bool> have_command_;     // commands_[r] answers this tick
  std::vector<bool> has_any_command_;  // commands_[r] holds some command of this session
  std::vector<Tick> command_tick_;     // the tick commands_[r] answers
  std::vector<Telemetry> telemetry_;
  nlohmann::json rejected_ = nlohmann::json::object();
  std::vector<RobotId> robots_lost_;
  std::uint64_t missed_commands_ = 0;
  std::uint64_t ticks_without_deliveries_ = 0;
};

// A world started right after one that was killed: the killed world's clients still hold its
// discovery server's shared-memory port, and Fast DDS in them re-creates the port when it finds
// its reader dead; a new server that opened it meanwhile could have it re-created from under it
// and never hear anyone. They let go once they notice the silence (3 s by default), then wait
// for the new server before they open its port again. So wait (a while at most) until no other
// process maps the port, unless a live server already reads it (that is refused below).
void wait_for_dead_worlds_clients(const idl::DdsOptions& dds) {
  const int port = dds.port();
  if (idl::port_reader(port) == idl::PortReader::alive) return;
  constexpr auto kAtMost = std::chrono::seconds(10);
  const auto start = std::chrono::steady_clock::now();
  bool reported = false;
  while (!g_stop && idl::port_mapped_by_others(port) &&
         std::chrono::steady_clock::now() - start < kAtMost) {
    if (!reported) {
      spdlog::info("waiting (at most {} s) for the clients of a world that died on domain {} to "
                   "let go of its discovery port", kAtMost.count(), dds.domain_id);
      reported = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (reported) {
    spdlog::info("waited {:.1f} s", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"swarmsim world server: Box2D world and tick loop over Fast DDS"};
  Options opt;
  app.add_option("scenario", opt.scenario, "Scenario file (YAML)")->required();
  app.add_option("--set", opt.sets, "Override a scenario value: key.path=value (repeatable)");
  app.add_option("--seed", opt.seed, "Run seed");
  app.add_option("--out", opt.out, "Run directory to write");
  idl::add_dds_options(app, opt.dds, "--listen", "Address agents reach this server on");
  app.get_option("--lease")->description(
      "A robot whose agent sends no command for this long during a run is lost, s (the "
      "world's participants announce at least 10 s)");
  app.add_option("--join-timeout", opt.join_timeout_s, idl::kJoinTimeoutHelp);
  app.add_option("--log", opt.log_file, "Log file");
  CLI11_PARSE(app, argc, argv);
  idl::setup_process_logging("world_server", opt.log_file);
  signal(SIGINT, [](int) { g_stop = true; });
  signal(SIGTERM, [](int) { g_stop = true; });
  try {
    std::vector<std::string> sets = opt.sets;
    if (opt.seed) sets.push_back("seed=" + std::to_string(*opt.seed));
    const Scenario scenario = load_scenario(opt.scenario, sets);
    if (!opt.join_timeout_s) opt.join_timeout_s = idl::default_join_timeout_s(scenario.robots.count);
    if (!opt.out.empty()) make_run_dir(opt.out);
    if (opt.dds.local()) wait_for_dead_worlds_clients(opt.dds);
    // What a killed world (or its killed agents) left in /dev/shm: a new world must not reuse
    // its discovery port, and agents skip ids whose port files exist.
    if (const int n = idl::remove_stale_port_files(opt.dds.domain_id, opt.dds.port())) {
      spdlog::info("removed {} shared-memory port files that dead processes of domain {} left",
                   n, opt.dds.domain_id);
    }
    if (const int n = idl::remove_stale_kept_segments()) {
      spdlog::info("removed {} kept shared-memory segment names that killed processes left", n);
    }
    DistributedWorld world(scenario, opt);
    return world.run();
  } catch (const ScenarioError& e) {
    std::cerr << "error: invalid scenario:\n" << e.what();
    return kExitScenarioError;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
