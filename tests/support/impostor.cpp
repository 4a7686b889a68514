// A test-only participant that never joins but tries to drive robot K: it reads the world's
// session from the run configuration and the agent's session from the public join topic, and
// answers every frame of robot K with a command of its own (spinning at full speed). The world
// must refuse each as an impostor's (rejected_samples.impostor) and the run must be unchanged.
// With --security it uses the credentials of --identity (default agent_K) and tries whatever
// they allow: the endpoints its permissions refuse are reported ("impostor: refused ..."); with
// another robot's credentials it also asks to join as K (--join) and sends robot K's commands
// on that robot's command topic, timed by the world's status.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <mutex>
#include <thread>

#include "swarm/idl/cli.h"
#include "swarm/idl/participant.h"
#include "swarm_typesPubSubTypes.h"

namespace {

namespace dds = swarm::idl::dds;
std::atomic<bool> g_stop{false};

class Impostor : public dds::DataReaderListener {
 public:
  explicit Impostor(std::uint32_t robot) : robot_(robot) {}
  // `own`: the robot whose credentials it holds (secured runs), whose command topic it may use.
  void connect(swarm::idl::DdsNode& node, bool secured, std::uint32_t own, bool join) {
    namespace topics = swarm::idl::topics;
    writer_ = attempt([&] {
      return node.writer(
          node.topic<swarm_dds::ActuatorCommandPubSubType>(topics::command(robot_, secured)),
          node.stream_writer_qos(4));
    });
    if (!writer_ && secured && own != robot_) {
      writer_ = attempt([&] {
        return node.writer(
            node.topic<swarm_dds::ActuatorCommandPubSubType>(topics::command(own, true)),
            node.stream_writer_qos(4));
      });
    }
    if (join) {
      join_writer_ = attempt([&] {
        return node.writer(node.topic<swarm_dds::JoinRequestPubSubType>(topics::kJoinRequest),
                           swarm::idl::state_writer_qos());
      });
    }
    config_ = attempt([&] {
      return node.reader(node.topic<swarm_dds::RunConfigPubSubType>(topics::kRunConfig),
                         swarm::idl::state_reader_qos(), this);
    });
    status_ = attempt([&] {
      return node.reader(node.topic<swarm_dds::RunStatusPubSubType>(topics::kRunStatus),
                         swarm::idl::state_reader_qos(), this);
    });
    joins_ = attempt([&] {
      return node.reader(node.topic<swarm_dds::JoinRequestPubSubType>(topics::kJoinRequest),
                         swarm::idl::state_reader_qos(4), this);
    });
    frames_ = attempt([&] {
      return node.reader(node.topic<swarm_dds::SensorFramePubSubType>(topics::frame(robot_)),
                         node.stream_reader_qos(2), this);
    });
  }
  // Asks to join as robot K (with --join), once a second.
  void ask_to_join() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!join_writer_ || !world_session_) return;
    swarm_dds::JoinRequest j;
    j.robot_id(robot_);
    j.agent_session(kOwnSession);
    j.attempt(++attempts_);
    j.pid(12345);
    join_writer_->write(&j);
  }
  void on_data_available(dds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    dds::SampleInfo info;
    // By topic: a reader's first samples can come before its pointer is stored.
    namespace topics = swarm::idl::topics;
    const std::string topic = reader->get_topicdescription()->get_name();
    if (topic == topics::kRunConfig) {
      swarm_dds::RunConfig c;
      while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && !world_session_) {
          world_session_ = c.world_session();
          std::printf("impostor: heard world session %016llx\n",
                      static_cast<unsigned long long>(world_session_));
          std::fflush(stdout);
        }
      }
    } else if (topic == topics::kRunStatus) {
      swarm_dds::RunStatus st;
      while (reader->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
        // Without robot K's frames, commands for the ticks the status names.
        if (info.valid_data && !frames_ && st.phase() == 1) send(st.world_session(), st.tick());
      }
    } else if (topic == topics::kJoinRequest) {
      swarm_dds::JoinRequest j;
      while (reader->take_next_sample(&j, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && j.robot_id() == robot_) agent_session_ = j.agent_session();
      }
    } else if (topic == topics::frame(robot_)) {
      swarm_dds::SensorFrame f;
      while (reader->take_next_sample(&f, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || !agent_session_) continue;
        send(f.world_session(), f.tick());
      }
    }
  }
  // Called with mutex_ held: a command for robot K at `tick`.
  void send(std::uint64_t world_session, std::uint64_t tick) {
    if (!writer_) return;
    swarm_dds::ActuatorCommand c;
    c.robot_id(robot_);
    c.world_session(world_session);
    c.agent_session(agent_session_ ? agent_session_ : kOwnSession);
    c.tick(tick);
    c.left_mps(0.3);
    c.right_mps(-0.3);
    writer_->write(&c);
    ++sent_;
  }
  std::uint64_t sent() {
    std::lock_guard<std::mutex> lock(mutex_);
    return sent_;
  }
  bool frames_matched() {
    if (!frames_) return false;
    dds::SubscriptionMatchedStatus s;
    frames_->get_subscription_matched_status(s);
    return s.current_count > 0;
  }

 private:
  static constexpr std::uint64_t kOwnSession = 0x1badcafe;
  // The endpoint `make` creates, or nullptr if it is refused (reported).
  template <typename Make>
  static auto attempt(Make&& make) -> decltype(make()) {
    try {
      return make();
    } catch (const std::exception& e) {
      std::printf("impostor: refused: %s\n", e.what());
      std::fflush(stdout);
      return nullptr;
    }
  }

  std::uint32_t robot_;
  std::mutex mutex_;
  std::uint64_t world_session_ = 0, agent_session_ = 0, sent_ = 0;
  std::uint32_t attempts_ = 0;
  dds::DataWriter* writer_ = nullptr;
  dds::DataWriter* join_writer_ = nullptr;
  dds::DataReader *config_ = nullptr, *status_ = nullptr, *joins_ = nullptr, *frames_ = nullptr;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"test-only impostor: tries to drive a robot it never joined for"};
  swarm::idl::DdsOptions options;
  std::uint32_t robot = 0;
  double seconds = 30;
  app.add_option("--robot", robot)->required();
  app.add_option("--seconds", seconds, "stop after this long");
  std::string identity;
  app.add_option("--identity", identity, "whose DDS Security credentials (default agent_K)");
  bool join = false;
  app.add_flag("--join", join, "also ask to join as robot K, once a second");
  app.add_flag("--announce-to-world", options.announce_to_world,
               "without --security: announce to the world's participant as secured processes do "
               "(a secured world has no discovery server)");
  swarm::idl::add_dds_options(app, options, "--discovery", "World server address");
  CLI11_PARSE(app, argc, argv);
  options.security_identity = identity.empty() ? "agent_" + std::to_string(robot) : identity;
  std::uint32_t own = robot;
  if (options.security_identity.rfind("agent_", 0) == 0) {
    own = static_cast<std::uint32_t>(std::stoul(options.security_identity.substr(6)));
  }
  signal(SIGTERM, [](int) { g_stop = true; });
  // Far from the agents' ids, one per robot so that several impostors can run.
  options.participant_id = swarm::idl::kMaxParticipantId - static_cast<int>(robot % 64);
  if (!swarm::idl::wait_for_discovery_server(options, "impostor", [] { return g_stop.load(); })) {
    return 1;
  }
  Impostor impostor(robot);
  std::unique_ptr<swarm::idl::DdsNode> node;
  try {
    node = std::make_unique<swarm::idl::DdsNode>(options, "impostor", nullptr);
  } catch (const std::exception& e) {
    std::printf("impostor: no participant: %s\n", e.what());
    return 1;
  }
  impostor.connect(*node, options.secured(), own, join);
  auto next_join = std::chrono::steady_clock::now();
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  bool said = false;
  while (!g_stop && std::chrono::steady_clock::now() < end) {
    if (!said && impostor.frames_matched()) {
      std::printf("impostor: frame reader matched\n");
      std::fflush(stdout);
      said = true;
    }
    if (join && std::chrono::steady_clock::now() >= next_join) {
      impostor.ask_to_join();
      next_join += std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::printf("impostor sent %llu commands for robot %u\n",
              static_cast<unsigned long long>(impostor.sent()), robot);
  return 0;
}
