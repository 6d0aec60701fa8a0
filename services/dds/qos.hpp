// QoS: the topics of the isac DDS contract and the QoS of their writers and readers. The code
// defaults here are the profiles of config/qos/isac.xml, value for value; when a profiles file
// is loaded (FASTRTPS_DEFAULT_PROFILES_FILE) its profile of the same name wins. For lossy
// links a heartbeat period given by the program (DdsSettings::heartbeat_ms, from
// ISAC_DDS_HEARTBEAT_MS) sets every reliable writer's period (and zero repair delays) over both.
#pragma once

#include <string>

#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

namespace isac::dds {

// The topics of the contract.
enum class Channel {
  kScenario,
  kState,
  kObservation,
  kAction,
  kMessage,
  kEpisode,
  kControl,
  kAgentStatus,
  kPolicy,
  // Batched samples (isac-twin --batched): every UAV's observation of a step, one agent's answers.
  kObservationBatch,
  kAnswerBatch,
  // The twin's mode per run (running, paused, stopping): durable, keyed by run.
  kTwinMode
};

// Number of channels.
inline constexpr int kNumChannels = 12;

// What a channel promises: topic name, reliability, durability and history depth.
struct ChannelSpec {
  // Topic name, e.g. "isac/state".
  const char* topic;
  // XML profile stem, e.g. "isac_state" (profiles "isac_state_writer" / "isac_state_reader").
  const char* profile_stem;
  // RELIABLE (else BEST_EFFORT).
  bool reliable;
  // TRANSIENT_LOCAL (else VOLATILE).
  bool transient_local;
  // KEEP_LAST depth (per instance for keyed topics).
  int depth;
  // Keyed (by UAV; isac/agent_status and isac/answer_batch by agent): up to kMaxInstances instances of `depth` samples
  // each.
  bool keyed;
};

// Instances a keyed reader or writer holds: one per UAV (configs allow up to 1000 UAVs).
inline constexpr int kMaxInstances = 1024;

// The spec of a channel.
const ChannelSpec& channel_spec(Channel channel);

// Topic name of a channel.
inline const char* topic_name(Channel channel) { return channel_spec(channel).topic; }

// Heartbeat period of every reliable writer (ms); heartbeats are not piggybacked on samples and
// NACK/heartbeat response delays are zero, so a lost sample is repaired within about a period.
inline constexpr int kHeartbeatPeriodMs = 100;

// The range of a chosen heartbeat period (DdsSettings::heartbeat_ms, ISAC_DDS_HEARTBEAT_MS; ms).
inline constexpr int kMinHeartbeatMs = 1, kMaxHeartbeatMs = 10000;

// Sets a reliable writer's heartbeat period to `period_ms` and its NACK response and NACK
// suppression delays to zero (a lost sample is repaired about one period after it was sent).
void apply_heartbeat(eprosima::fastdds::dds::DataWriterQos& qos, int period_ms);
// Sets a reliable reader's heartbeat response delay to zero (it NACKs at once).
void apply_heartbeat(eprosima::fastdds::dds::DataReaderQos& qos);

// Partition of UAV `uav_id`'s observations ("uav/3"): the twin writes each UAV's observations
// in its own partition, so an agent's reader matches only the writers of the UAVs it serves
// and no other agent is woken (a content filter would still send every reader a GAP per
// sample). Partitions are set in code; the XML profiles hold the rest of the QoS.
std::string uav_partition(int uav_id);

// Partition pattern matching every UAV's observations (for tools that want them all).
inline constexpr const char* kAllUavsPartition = "uav/*";

// Name of the XML profile of a channel's writer ("isac_<name>_writer") and reader.
std::string writer_profile_name(Channel channel);
std::string reader_profile_name(Channel channel);

// The code defaults (equal to the XML profiles).
eprosima::fastdds::dds::DataWriterQos default_writer_qos(Channel channel);
eprosima::fastdds::dds::DataReaderQos default_reader_qos(Channel channel);

// The QoS to use: the loaded XML profile when there is one, else the code default; then the
// settings XML cannot express (unlimited writer-side content filters), and for reliable
// endpoints the heartbeat `heartbeat_ms` when it is not 0 (apply_heartbeat; 0 = the profiles').
eprosima::fastdds::dds::DataWriterQos writer_qos(eprosima::fastdds::dds::Publisher& publisher, Channel channel,
                                                 int heartbeat_ms);
eprosima::fastdds::dds::DataReaderQos reader_qos(eprosima::fastdds::dds::Subscriber& subscriber, Channel channel,
                                                 int heartbeat_ms);

}  // namespace isac::dds
