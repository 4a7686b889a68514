// The agents' join-reply reader (idl::join_reply_reader_qos) takes none of the replies the
// world's transient-local writer keeps for the robots that joined before it, and every reply
// written after it matched. Two participants of this process on DDS domain 18, loopback.
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "swarm/idl/participant.h"
#include "swarm_typesPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;

constexpr int kDomain = 18;

class Replies : public fdds::DataReaderListener {
 public:
  void on_data_available(fdds::DataReader* reader) override {
    swarm_dds::JoinReply r;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      robots_.insert(r.robot_id());
    }
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    matched_ = s.current_count;
  }
  std::set<std::uint32_t> robots() {
    std::lock_guard<std::mutex> lock(mutex_);
    return robots_;
  }
  std::atomic<int> matched_{0};

 private:
  std::mutex mutex_;
  std::set<std::uint32_t> robots_;
};

template <typename Done>
bool wait_for(Done done, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

swarm_dds::JoinReply reply(std::uint32_t robot) {
  swarm_dds::JoinReply r;
  r.robot_id(robot);
  r.agent_session(1000 + robot);
  r.world_session(7);
  r.accepted(true);
  return r;
}

}  // namespace

TEST_CASE("a late agent's join-reply reader gets only the replies written after it matched") {
  swarm::idl::DdsOptions server;
  server.domain_id = kDomain;
  server.discovery_server = true;
  swarm::idl::DdsNode world(server, "test_world", nullptr);
  fdds::DataWriter* writer =
      world.writer(world.topic<swarm_dds::JoinReplyPubSubType>(swarm::idl::topics::kJoinReply),
                   swarm::idl::state_writer_qos());
  REQUIRE(writer);
  for (std::uint32_t robot = 0; robot < 10; ++robot) {
    auto r = reply(robot);
    REQUIRE(writer->write(&r));
  }

  swarm::idl::DdsOptions client;
  client.domain_id = kDomain;
  swarm::idl::DdsNode agents(client, "test_agents", nullptr);
  auto* topic = agents.topic<swarm_dds::JoinReplyPubSubType>(swarm::idl::topics::kJoinReply);
  Replies late, history;  // the agents' reader; a transient-local one beside it, as before
  agents.reader(topic, swarm::idl::join_reply_reader_qos(), &late);
  agents.reader(topic, swarm::idl::state_reader_qos(4), &history);
  REQUIRE(wait_for([&] { return late.matched_ > 0 && history.matched_ > 0; }, 20s));
  // Both readers matched the writer: its history reaches the transient-local one only.
  REQUIRE(wait_for([&] { return history.robots().size() == 10; }, 20s));
  std::this_thread::sleep_for(500ms);
  CHECK(late.robots().empty());

  // A reply written once the writer has matched the readers reaches both.
  REQUIRE(wait_for(
      [&] {
        fdds::PublicationMatchedStatus s;
        writer->get_publication_matched_status(s);
        return s.current_count >= 2;
      },
      20s));
  auto r = reply(42);
  REQUIRE(writer->write(&r));
  REQUIRE(wait_for([&] { return late.robots().count(42) == 1; }, 20s));
  CHECK(late.robots() == std::set<std::uint32_t>{42});
  CHECK(history.robots().count(42) == 1);
}
