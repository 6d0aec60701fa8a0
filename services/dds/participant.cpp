#include "services/dds/participant.hpp"

#include <cstring>
#include <memory>
#include <stdexcept>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "isac_idl/isacPubSubTypes.h"
#include "isac_idl/isacTypeObject.h"
#include "services/dds/health.hpp"
#include "services/dds/security.hpp"

namespace isac::dds {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastdds::rtps;
using RC = eprosima::fastrtps::types::ReturnCode_t;

const char* const kStatisticsTopics =
    "HISTORY_LATENCY_TOPIC;NETWORK_LATENCY_TOPIC;PUBLICATION_THROUGHPUT_TOPIC;"
    "SUBSCRIPTION_THROUGHPUT_TOPIC;RTPS_SENT_TOPIC;RTPS_LOST_TOPIC;HEARTBEAT_COUNT_TOPIC;"
    "ACKNACK_COUNT_TOPIC;NACKFRAG_COUNT_TOPIC;GAP_COUNT_TOPIC;DATA_COUNT_TOPIC;RESENT_DATAS_TOPIC;"
    "SAMPLE_DATAS_TOPIC;PDP_PACKETS_TOPIC;EDP_PACKETS_TOPIC;DISCOVERY_TOPIC;PHYSICAL_DATA_TOPIC";

namespace {

fdds::TypeSupport type_of(Channel channel) {
  switch (channel) {
    case Channel::kScenario:
      return fdds::TypeSupport(new isac::msg::ScenarioInfoPubSubType());
    case Channel::kState:
      return fdds::TypeSupport(new isac::msg::ScenarioStatePubSubType());
    case Channel::kObservation:
      return fdds::TypeSupport(new isac::msg::ObservationPubSubType());
    case Channel::kAction:
      return fdds::TypeSupport(new isac::msg::ActionPubSubType());
    case Channel::kMessage:
      return fdds::TypeSupport(new isac::msg::MessagePubSubType());
    case Channel::kEpisode:
      return fdds::TypeSupport(new isac::msg::EpisodeEventPubSubType());
    case Channel::kControl:
      return fdds::TypeSupport(new isac::msg::ControlEventPubSubType());
    case Channel::kAgentStatus:
      return fdds::TypeSupport(new isac::msg::AgentStatusPubSubType());
    case Channel::kPolicy:
      return fdds::TypeSupport(new isac::msg::PolicyOfferPubSubType());
    case Channel::kObservationBatch:
      return fdds::TypeSupport(new isac::msg::ObservationBatchPubSubType());
    case Channel::kAnswerBatch:
      return fdds::TypeSupport(new isac::msg::AnswerBatchPubSubType());
    case Channel::kTwinMode:
      return fdds::TypeSupport(new isac::msg::TwinModePubSubType());
  }
  throw std::logic_error("type_of: unknown channel");
}

// With DDS Security on (identity folder `dir`), the likely reason an endpoint is refused.
std::string denied_hint(const std::string& dir) {
  return dir.empty() ? "" : " (DDS Security: the permissions of " + dir + " do not allow it?)";
}

// Adds a shared-memory transport of at least `segment_bytes` (0: the transport's default)
// unless `qos` has one already, which then grows to that size.
void add_shared_memory(fdds::DomainParticipantQos& qos, uint32_t segment_bytes) {
  for (auto& t : qos.transport().user_transports) {
    auto shm = std::dynamic_pointer_cast<frtps::SharedMemTransportDescriptor>(t);
    if (!shm) continue;
    if (shm->segment_size() < segment_bytes) {
      auto larger = std::make_shared<frtps::SharedMemTransportDescriptor>(*shm);
      larger->segment_size(segment_bytes);
      t = larger;
    }
    return;
  }
  auto shm = std::make_shared<frtps::SharedMemTransportDescriptor>();
  if (segment_bytes > shm->segment_size()) shm->segment_size(segment_bytes);
  qos.transport().user_transports.push_back(shm);
}

// Throws naming `heartbeat_ms` unless it is 0 or in [kMinHeartbeatMs, kMaxHeartbeatMs].
void check_heartbeat(int heartbeat_ms) {
  if (heartbeat_ms == 0 || (heartbeat_ms >= kMinHeartbeatMs && heartbeat_ms <= kMaxHeartbeatMs)) return;
  throw std::runtime_error("heartbeat_ms = " + std::to_string(heartbeat_ms) +
                           ": expected 0 (the profiles' period) or milliseconds in [" +
                           std::to_string(kMinHeartbeatMs) + ", " + std::to_string(kMaxHeartbeatMs) + "]");
}

}  // namespace

fdds::DomainParticipantQos default_participant_qos(const std::string& name) {
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.clear();
  auto udp = std::make_shared<frtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = {"127.0.0.1"};
  qos.transport().user_transports.push_back(udp);
  // Dead peers are dropped after 3 s (config/qos/isac.xml says why).
  qos.wire_protocol().builtin.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(3, 0);
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(1, 0);
  return qos;
}

bool is_loopback_only(const fdds::DomainParticipantQos& qos, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (qos.transport().use_builtin_transports) return fail("builtin transports are on (they use every interface)");
  if (qos.transport().user_transports.empty()) return fail("no transport configured");
  for (const auto& t : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<frtps::SharedMemTransportDescriptor>(t)) continue;
    auto udp = std::dynamic_pointer_cast<frtps::UDPv4TransportDescriptor>(t);
    if (!udp) return fail("a transport other than UDPv4 and shared memory is configured");
    if (udp->interfaceWhiteList.empty()) return fail("a UDPv4 transport has no interface whitelist");
    for (const auto& a : udp->interfaceWhiteList) {
      if (a != "127.0.0.1") return fail("a UDPv4 transport whitelists " + a);
    }
  }
  return true;
}

fdds::DomainParticipantQos participant_qos(const std::string& name, bool statistics, const DdsSettings& settings) {
  fdds::DomainParticipantQos qos;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // Fast DDS 2.9.1 reads FASTRTPS_DEFAULT_PROFILES_FILE lazily, in the first create_participant;
  // get_participant_qos_from_profile does not, so without this a process's first participant
  // would ignore the profile (and the refusal rule). Loads once; later calls do nothing.
  factory->load_profiles();
  if (factory->get_participant_qos_from_profile("isac_participant", qos) == RC::RETCODE_OK) {
    std::string why;
    if (!is_loopback_only(qos, &why) && !settings.allow_network) {
      log_line("refusing the XML participant profile: " + why +
               "; using the loopback-only default (set ISAC_DDS_ALLOW_NETWORK=1 to allow it)");
      qos = default_participant_qos(name);
    }
    qos.name(name);
  } else {
    qos = default_participant_qos(name);
  }
  if (statistics) {
    qos.properties().properties().emplace_back("fastdds.statistics", kStatisticsTopics);
  }
  apply_transport_choice(qos, settings.transport);
  check_heartbeat(settings.heartbeat_ms);  // refused before the participant joins
  apply_discovery_server(qos, settings.discovery_servers);
  if (!settings.security_dir.empty()) apply_security(qos, settings.security_dir);
  return qos;
}

void apply_transport_choice(fdds::DomainParticipantQos& qos, const TransportChoice& choice) {
  if (choice.kind == TransportChoice::Kind::kLoopback) return;
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.clear();
  auto udp = std::make_shared<frtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = choice.whitelist;
  qos.transport().user_transports.push_back(udp);
}

frtps::RemoteServerList_t discovery_server_list(const std::string& servers) {
  frtps::RemoteServerList_t list;
  if (!frtps::load_environment_server_info(servers, list) || list.empty()) {
    throw std::invalid_argument(
        "expected ADDRESS:PORT[;ADDRESS:PORT...] (the discovery servers, the i-th started with `fastdds discovery -i "
        "i`)");
  }
  return list;
}

void apply_discovery_server(fdds::DomainParticipantQos& qos, const std::string& servers) {
  auto& discovery = qos.wire_protocol().builtin.discovery_config;
  if (servers.empty() || discovery.discoveryProtocol != eprosima::fastrtps::rtps::DiscoveryProtocol::SIMPLE) return;
  try {
    discovery.m_DiscoveryServers = discovery_server_list(servers);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("discovery servers = " + servers + ": " + e.what());
  }
  discovery.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol::CLIENT;
}

Participant::Participant(const ParticipantOptions& options) {
  if (options.domain < 0 || options.domain > kMaxDomainId) {
    throw std::runtime_error("domain = " + std::to_string(options.domain) + ": expected a DDS domain id in [0, " +
                             std::to_string(kMaxDomainId) + "]");
  }
  // TypeObjects of the types, for DDS-SQL content filters and introspection tools.
  registerisacTypes();
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  auto qos = participant_qos(options.name, options.statistics, options.settings);
  heartbeat_ms_ = options.settings.heartbeat_ms;
  security_dir_ = options.settings.security_dir;
  if (options.shared_memory) add_shared_memory(qos, options.shm_segment_bytes);
  discovery_client_ = qos.wire_protocol().builtin.discovery_config.discoveryProtocol ==
                      eprosima::fastrtps::rtps::DiscoveryProtocol::CLIENT;
  participant_ = factory->create_participant(options.domain, qos);
  if (!participant_) throw std::runtime_error("Fast DDS refused to create the participant");
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("Fast DDS refused to create the publisher or subscriber");
  }
}

Participant::~Participant() {
  if (!participant_) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::topic(Channel channel) {
  auto it = topics_.find(static_cast<int>(channel));
  if (it != topics_.end()) return it->second;
  fdds::TypeSupport type = type_of(channel);
  if (discovery_client_) {
    // fast-discovery-server 2.9.1 crashes on our type objects (see apply_discovery_server).
    type->auto_fill_type_object(false);
    type->auto_fill_type_information(false);
  }
  if (type.register_type(participant_) != RC::RETCODE_OK) {
    throw std::runtime_error(std::string("cannot register the type of ") + topic_name(channel));
  }
  fdds::Topic* t = participant_->create_topic(topic_name(channel), type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error(std::string("cannot create topic ") + topic_name(channel));
  topics_[static_cast<int>(channel)] = t;
  return t;
}

fdds::ContentFilteredTopic* Participant::filtered_topic(Channel channel, const std::string& name,
                                                        const std::string& expression) {
  fdds::ContentFilteredTopic* t = participant_->create_contentfilteredtopic(name, topic(channel), expression, {});
  if (!t) throw std::runtime_error("cannot create the filtered topic \"" + expression + "\"");
  return t;
}

fdds::Publisher* Participant::publisher_for(const std::vector<std::string>& partitions) {
  if (partitions.empty()) return publisher_;
  std::string key;
  for (const auto& p : partitions) key += p + '\n';
  auto it = partitioned_publishers_.find(key);
  if (it != partitioned_publishers_.end()) return it->second;
  fdds::PublisherQos qos = fdds::PUBLISHER_QOS_DEFAULT;
  for (const auto& p : partitions) qos.partition().push_back(p.c_str());
  fdds::Publisher* pub = participant_->create_publisher(qos);
  if (!pub) throw std::runtime_error("cannot create a publisher for partition " + partitions.front());
  partitioned_publishers_[key] = pub;
  return pub;
}

fdds::Subscriber* Participant::subscriber_for(const std::vector<std::string>& partitions) {
  if (partitions.empty()) return subscriber_;
  std::string key;
  for (const auto& p : partitions) key += p + '\n';
  auto it = partitioned_subscribers_.find(key);
  if (it != partitioned_subscribers_.end()) return it->second;
  fdds::SubscriberQos qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  for (const auto& p : partitions) qos.partition().push_back(p.c_str());
  fdds::Subscriber* sub = participant_->create_subscriber(qos);
  if (!sub) throw std::runtime_error("cannot create a subscriber for partition " + partitions.front());
  partitioned_subscribers_[key] = sub;
  return sub;
}

fdds::DataWriter* Participant::writer(Channel channel, fdds::DataWriterListener* listener,
                                      const std::vector<std::string>& partitions) {
  fdds::Publisher* pub = publisher_for(partitions);
  fdds::DataWriter* w = pub->create_datawriter(topic(channel), writer_qos(*pub, channel, heartbeat_ms_), listener,
                                               fdds::StatusMask::all());
  if (!w)
    throw std::runtime_error(std::string("cannot create a writer on ") + topic_name(channel) +
                             denied_hint(security_dir_));
  return w;
}

fdds::DataReader* Participant::reader(Channel channel, fdds::DataReaderListener* listener,
                                      const std::vector<std::string>& partitions, fdds::TopicDescription* filtered) {
  fdds::Subscriber* sub = subscriber_for(partitions);
  fdds::TopicDescription* description = filtered ? filtered : static_cast<fdds::TopicDescription*>(topic(channel));
  fdds::DataReader* r =
      sub->create_datareader(description, reader_qos(*sub, channel, heartbeat_ms_), listener, fdds::StatusMask::all());
  if (!r)
    throw std::runtime_error(std::string("cannot create a reader on ") + topic_name(channel) +
                             denied_hint(security_dir_));
  return r;
}

std::string guid_prefix_text(const std::array<uint8_t, 12>& prefix) {
  static const char* const kHex = "0123456789abcdef";
  std::string text;
  for (uint8_t b : prefix) {
    if (!text.empty()) text += '.';
    text += kHex[b >> 4];
    text += kHex[b & 15];
  }
  return text;
}

std::string guid_prefix_text(const fdds::DomainParticipant& participant) {
  std::array<uint8_t, 12> prefix;
  std::memcpy(prefix.data(), participant.guid().guidPrefix.value, prefix.size());
  return guid_prefix_text(prefix);
}

}  // namespace isac::dds
