#include "swarm/idl/participant.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <sstream>
#include <stdexcept>

namespace swarm::idl {

namespace rtps = eprosima::fastrtps::rtps;

DdsOptions dds_options_from_env(DdsOptions base) {
  if (const char* d = std::getenv("SWARM_DOMAIN")) base.domain_id = std::atoi(d);
  if (const char* s = std::getenv("SWARM_DISCOVERY")) {
    const std::string v = s;
    const auto colon = v.rfind(':');
    base.discovery_host = v.substr(0, colon);
    if (colon != std::string::npos) base.discovery_port = std::atoi(v.c_str() + colon + 1);
  }
  return base;
}

void setup_process_logging(const std::string& name, const std::string& file) {
  std::vector<spdlog::sink_ptr> sinks;
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  console->set_level(spdlog::level::warn);
  sinks.push_back(console);
  if (!file.empty()) sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(file, true));
  auto logger = std::make_shared<spdlog::logger>(name, sinks.begin(), sinks.end());
  logger->set_level(std::getenv("SWARM_DEBUG") ? spdlog::level::debug : spdlog::level::info);
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

namespace {

// The most robots (instances of a keyed topic) one run may have.
constexpr int kMaxInstances = 8192;

// Sizes the history: the default keeps only 10 instances of a keyed topic, which would ignore
// the joins and commands of every robot past the tenth. Samples are sized by their content,
// not by the IDL bounds (a WorldState's bound is megabytes).
template <typename Qos>
void size_history(Qos& q, int depth) {
  q.history().depth = depth;
  q.resource_limits().max_instances = kMaxInstances;
  q.resource_limits().max_samples_per_instance = depth;
  q.resource_limits().max_samples = kMaxInstances * depth;
  q.resource_limits().allocated_samples = 64;
  q.endpoint().history_memory_policy = rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
}

// Reliable, keep-last `depth` per instance, with the given durability.
template <typename Qos>
Qos reliable_keep_last(Qos q, dds::DurabilityQosPolicyKind durability, int depth) {
  q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = durability;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  size_history(q, depth);
  return q;
}

}  // namespace

dds::DataWriterQos state_writer_qos() {
  return reliable_keep_last(dds::DATAWRITER_QOS_DEFAULT, dds::TRANSIENT_LOCAL_DURABILITY_QOS, 1);
}

dds::DataReaderQos state_reader_qos(int depth) {
  return reliable_keep_last(dds::DATAREADER_QOS_DEFAULT, dds::TRANSIENT_LOCAL_DURABILITY_QOS,
                            depth);
}

dds::DataWriterQos stream_writer_qos(int depth) {
  dds::DataWriterQos q =
      reliable_keep_last(dds::DATAWRITER_QOS_DEFAULT, dds::VOLATILE_DURABILITY_QOS, depth);
  q.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  // Heartbeats every 250 ms: a lost sample is repaired within a few ticks, not after the 3 s
  // default, without flooding the host with heartbeats of hundreds of writers.
  q.reliable_writer_qos().times.heartbeatPeriod = {0, 250 * 1000 * 1000};
  return q;
}

dds::DataReaderQos stream_reader_qos(int depth) {
  return reliable_keep_last(dds::DATAREADER_QOS_DEFAULT, dds::VOLATILE_DURABILITY_QOS, depth);
}

void LoggingParticipantListener::on_offered_incompatible_qos(
    dds::DataWriter* writer, const dds::OfferedIncompatibleQosStatus& status) {
  spdlog::warn("{}: QoS mismatch: writer on {} is incompatible with a reader (policy id {})",
               name_, writer->get_topic()->get_name(), status.last_policy_id);
}

void LoggingParticipantListener::on_requested_incompatible_qos(
    dds::DataReader* reader, const dds::RequestedIncompatibleQosStatus& status) {
  spdlog::warn("{}: QoS mismatch: reader on {} is incompatible with a writer (policy id {})",
               name_, reader->get_topicdescription()->get_name(), status.last_policy_id);
}

DdsNode::DdsNode(const DdsOptions& options, const std::string& name,
                 dds::DomainParticipantListener* listener) {
  dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  auto& wire = qos.wire_protocol();
  // Ports: 7400 + 1000 * domain + 10 + 2 * participant id, so each domain has room for ~490
  // participants without running into the next domain's ports (the default gain, 250, leaves
  // 120: past that Fast DDS silently fails to create participants).
  wire.port.domainIDGain = 1000;
  wire.builtin.mutation_tries = 500;
  if (options.participant_id >= 0) wire.participant_id = options.participant_id;
  auto& disc = wire.builtin.discovery_config;
  disc.leaseDuration = eprosima::fastrtps::Duration_t(options.lease_s);
  disc.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(options.lease_s / 4.0);
  disc.discoveryServer_client_syncperiod = eprosima::fastrtps::Duration_t(0, 450 * 1000 * 1000);

  rtps::Locator_t server_locator;
  rtps::IPLocator::setIPv4(server_locator, options.discovery_host);
  server_locator.port = static_cast<std::uint32_t>(options.port());
  rtps::GuidPrefix_t server_prefix;
  std::istringstream(rtps::DEFAULT_ROS2_SERVER_GUIDPREFIX) >> server_prefix;
  server_prefix.value[2] = static_cast<rtps::octet>(options.domain_id & 0xff);
  if (options.discovery_server) {
    disc.discoveryProtocol = rtps::DiscoveryProtocol::SERVER;
    wire.prefix = server_prefix;
    wire.builtin.metatrafficUnicastLocatorList.push_back(server_locator);
  } else {
    disc.discoveryProtocol = rtps::DiscoveryProtocol::CLIENT;
    rtps::RemoteServerAttributes server;
    server.guidPrefix = server_prefix;
    server.metatrafficUnicastLocatorList.push_back(server_locator);
    disc.m_DiscoveryServers.push_back(server);
  }

  // Shared memory between processes of one host, UDP for everything else; loopback only when
  // the whole run is on this host.
  qos.transport().use_builtin_transports = false;
  auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
  shm->segment_size(4 * 1024 * 1024);
  qos.transport().user_transports.push_back(shm);
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  if (options.discovery_host.rfind("127.", 0) == 0) udp->interfaceWhiteList.push_back("127.0.0.1");
  qos.transport().user_transports.push_back(udp);

  // Only these: with data statuses on, the participant would swallow the readers' data.
  const dds::StatusMask mask =
      dds::StatusMask::requested_incompatible_qos() << dds::StatusMask::offered_incompatible_qos();
  auto* factory = dds::DomainParticipantFactory::get_instance();
  participant_ = factory->create_participant(options.domain_id, qos, listener, mask);
  if (!participant_ && options.participant_id >= 0) {
    // The fixed id's ports are taken (e.g. a second process for the same robot): let Fast DDS
    // pick a free id instead.
    spdlog::info("{}: participant id {} is taken, using a free one", name, options.participant_id);
    wire.participant_id = -1;
    participant_ = factory->create_participant(options.domain_id, qos, listener, mask);
  }
  if (!participant_) {
    throw std::runtime_error("cannot create the DDS participant " + name + " on domain " +
                             std::to_string(options.domain_id));
  }
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) throw std::runtime_error("cannot create publisher/subscriber");
}

DdsNode::~DdsNode() {
  if (participant_) {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

dds::DataWriter* DdsNode::writer(dds::Topic* topic, const dds::DataWriterQos& qos,
                                 dds::DataWriterListener* listener) {
  dds::DataWriter* w = publisher_->create_datawriter(topic, qos, listener);
  if (!w) throw std::runtime_error("cannot create a DDS writer on " + topic->get_name());
  return w;
}

dds::DataReader* DdsNode::reader(dds::Topic* topic, const dds::DataReaderQos& qos,
                                 dds::DataReaderListener* listener) {
  dds::DataReader* r = subscriber_->create_datareader(topic, qos, listener);
  if (!r) throw std::runtime_error("cannot create a DDS reader on " + topic->get_name());
  return r;
}

}  // namespace swarm::idl
