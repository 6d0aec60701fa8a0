// Participant: the one DomainParticipant of an isac program, on this machine only unless a
// deployment deliberately says otherwise. The default transport configuration turns the
// builtin transports off and uses UDPv4 whitelisted to 127.0.0.1 (no shared memory), set
// here in code and identically in config/qos/isac.xml (profile "isac_participant"), with a
// 3 s participant lease so that a killed peer is dropped quickly (see there). A loaded
// profile that would open other interfaces is refused (the loopback default is used instead)
// unless DdsSettings::allow_network. The deployment's settings (settings.hpp: transports,
// heartbeat, discovery servers, security) come in ParticipantOptions::settings; nothing here
// reads the environment. Fast DDS statistics are switched on by the flag
// (ParticipantOptions::statistics) or by Fast DDS's own FASTDDS_STATISTICS variable.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>

#include "services/dds/qos.hpp"
#include "services/dds/settings.hpp"

namespace isac::dds {

// Highest domain id the programs accept (Fast DDS's UDP port formula allows up to 232).
inline constexpr int kMaxDomainId = 232;

// The statistics topics enabled by ParticipantOptions::statistics (what Fast DDS Monitor reads).
extern const char* const kStatisticsTopics;

// The code default participant QoS: builtin transports off, UDPv4 on 127.0.0.1 only.
eprosima::fastdds::dds::DomainParticipantQos default_participant_qos(const std::string& name);

// Whether `qos` keeps all traffic on this machine (builtin transports off, only UDPv4 with a
// whitelist of 127.0.0.1 and shared memory); otherwise `why` says what opens it.
bool is_loopback_only(const eprosima::fastdds::dds::DomainParticipantQos& qos, std::string* why);

// The participant QoS to use: the XML profile "isac_participant" when a profiles file is
// loaded and it is loopback-only (or settings.allow_network), else the code default; then
// `settings`' transports, discovery servers and security. Loads the default profiles file
// (FASTRTPS_DEFAULT_PROFILES_FILE, read by Fast DDS itself) first, so the profile holds from a
// process's first participant on. Throws std::runtime_error naming a bad setting.
eprosima::fastdds::dds::DomainParticipantQos participant_qos(const std::string& name, bool statistics,
                                                             const DdsSettings& settings);

// Replaces the transports of `qos` by `choice`'s (nothing for kLoopback).
void apply_transport_choice(eprosima::fastdds::dds::DomainParticipantQos& qos, const TransportChoice& choice);

// The discovery servers of `servers` ("ADDR:PORT[;ADDR:PORT...]", the i-th entry the server
// of `fastdds discovery -i i`); throws std::invalid_argument saying what is expected when it
// does not parse or lists none.
eprosima::fastdds::rtps::RemoteServerList_t discovery_server_list(const std::string& servers);

// When `servers` is not empty and `qos` uses simple discovery, `qos` becomes a discovery
// CLIENT of those servers (no multicast discovery; `isac monitor` is such a client too);
// empty: nothing changes. Throws std::runtime_error naming the value when it does not parse.
// A client's topics announce no TypeObject / TypeInformation: Debian's fast-discovery-server
// 2.9.1 crashes (SIGSEGV in TypeObjectFactory, building a dynamic type of a sequence) on the
// first endpoint of ours that carries them (measured); local DDS-SQL filters still have the
// types. (Fast DDS 2.9.1 also reads ROS_DISCOVERY_SERVER itself for participants with simple
// discovery; the programs pass it here, so that a Participant knows it is a client.)
void apply_discovery_server(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& servers);

// How to create a Participant.
struct ParticipantOptions {
  // DDS domain id in [0, kMaxDomainId].
  int domain = 0;
  // Participant name shown by discovery tools.
  std::string name = "isac";
  // Enable the Fast DDS statistics DataWriters (kStatisticsTopics).
  bool statistics = false;
  // Add Fast DDS's shared-memory transport beside UDPv4 on loopback. Off by default: Fast DDS
  // 2.9.1's shared-memory sender keeps its mapping of a peer's port segment, and a peer
  // restarted on the same port recreates that segment, so every later sample goes into the
  // dead mapping (eProsima/Fast-DDS#5053; docs/twin.md, "Transport"). UDP on loopback has no
  // such state: a restarted process is heard from its first sample.
  bool shared_memory = false;
  // With shared_memory: the segment this participant's samples are written into, at least
  // (bytes; 0 = the transport's, Fast DDS's 512 KiB).
  uint32_t shm_segment_bytes = 0;
  // The deployment's transports, heartbeat, discovery servers, security and profile rule
  // (filled by a program's main; the defaults: loopback, profiles' heartbeat, no security).
  DdsSettings settings{};
};

// A participant's GUID prefix (12 bytes) as text, "01.0f.a2...." (how logs name agents).
std::string guid_prefix_text(const std::array<uint8_t, 12>& prefix);
// The GUID prefix of `participant` as text.
std::string guid_prefix_text(const eprosima::fastdds::dds::DomainParticipant& participant);

// Owns a DomainParticipant with one Publisher and one Subscriber; deleting it deletes every
// entity it created. Throws std::runtime_error when Fast DDS refuses an entity.
class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // The Fast DDS participant.
  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  // The topic of a channel (its type registered on first use).
  eprosima::fastdds::dds::Topic* topic(Channel channel);
  // A content-filtered view of a channel's topic (DDS-SQL expression on the sample's fields).
  eprosima::fastdds::dds::ContentFilteredTopic* filtered_topic(Channel channel, const std::string& name,
                                                               const std::string& expression);
  // A writer on a channel with its QoS (writer_qos) and listener (may be null), in a
  // publisher of the given partitions (none: the default partition).
  eprosima::fastdds::dds::DataWriter* writer(Channel channel, eprosima::fastdds::dds::DataWriterListener* listener,
                                             const std::vector<std::string>& partitions = {});
  // A reader on a channel (or on `filtered`, a filtered_topic of it), in a subscriber of the
  // given partitions (none: the default partition; "uav/*" matches every UAV partition).
  eprosima::fastdds::dds::DataReader* reader(Channel channel, eprosima::fastdds::dds::DataReaderListener* listener,
                                             const std::vector<std::string>& partitions = {},
                                             eprosima::fastdds::dds::TopicDescription* filtered = nullptr);

 private:
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<int, eprosima::fastdds::dds::Topic*> topics_;
  // A discovery-server client (apply_discovery_server): its topics announce no type objects.
  bool discovery_client_ = false;
  // The reliable writers' heartbeat (ms; 0 = the profiles'), from ParticipantOptions::settings.
  int heartbeat_ms_ = 0;
  // The DDS Security identity folder ("" = off), named when an endpoint is refused.
  std::string security_dir_;
  std::map<std::string, eprosima::fastdds::dds::Publisher*> partitioned_publishers_;
  std::map<std::string, eprosima::fastdds::dds::Subscriber*> partitioned_subscribers_;

  // The publisher / subscriber of a partition list (created on first use).
  eprosima::fastdds::dds::Publisher* publisher_for(const std::vector<std::string>& partitions);
  eprosima::fastdds::dds::Subscriber* subscriber_for(const std::vector<std::string>& partitions);
};

}  // namespace isac::dds
