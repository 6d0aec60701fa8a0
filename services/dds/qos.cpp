#include "services/dds/qos.hpp"

#include <limits>
#include <string>

namespace isac::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {

const ChannelSpec kSpecs[kNumChannels] = {
    {"isac/scenario", "isac_scenario", true, true, 1, false},
    {"isac/state", "isac_state", false, false, 1, false},
    {"isac/observation", "isac_observation", true, true, 1, true},
    {"isac/action", "isac_action", true, true, 1, true},
    {"isac/message", "isac_message", true, true, 1, true},
    {"isac/episode", "isac_episode", true, true, 16, false},
    {"isac/control", "isac_control", true, false, 16, false},
    {"isac/agent_status", "isac_agent_status", true, true, 1, true},
    {"isac/policy", "isac_policy", true, true, 1, false},
    {"isac/observation_batch", "isac_observation_batch", true, true, 1, false},
    {"isac/answer_batch", "isac_answer_batch", true, true, 1, true},
    {"isac/twin_mode", "isac_twin_mode", true, true, 1, true},
};

template <class Qos>
void apply_common(Qos& qos, const ChannelSpec& s) {
  qos.reliability().kind = s.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos.durability().kind = s.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = s.depth;
  qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  if (s.keyed) {
    qos.resource_limits().max_instances = kMaxInstances;
    qos.resource_limits().max_samples_per_instance = s.depth;
    qos.resource_limits().max_samples = kMaxInstances * s.depth;
  }
}

}  // namespace

const ChannelSpec& channel_spec(Channel channel) { return kSpecs[static_cast<int>(channel)]; }

std::string uav_partition(int uav_id) { return "uav/" + std::to_string(uav_id); }

std::string writer_profile_name(Channel channel) { return std::string(channel_spec(channel).profile_stem) + "_writer"; }

std::string reader_profile_name(Channel channel) { return std::string(channel_spec(channel).profile_stem) + "_reader"; }

fdds::DataWriterQos default_writer_qos(Channel channel) {
  const ChannelSpec& s = channel_spec(channel);
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  apply_common(qos, s);
  if (s.reliable) {
    qos.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, kHeartbeatPeriodMs * 1000000u);
    qos.reliable_writer_qos().times.nackResponseDelay = eprosima::fastrtps::Duration_t(0, 0u);
    qos.reliable_writer_qos().disable_heartbeat_piggyback = true;
  }
  return qos;
}

fdds::DataReaderQos default_reader_qos(Channel channel) {
  const ChannelSpec& s = channel_spec(channel);
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  apply_common(qos, s);
  if (s.reliable) qos.reliable_reader_qos().times.heartbeatResponseDelay = eprosima::fastrtps::Duration_t(0, 0u);
  return qos;
}

void apply_heartbeat(fdds::DataWriterQos& qos, int period_ms) {
  if (qos.reliability().kind != fdds::RELIABLE_RELIABILITY_QOS) return;
  auto& times = qos.reliable_writer_qos().times;
  times.heartbeatPeriod =
      eprosima::fastrtps::Duration_t(period_ms / 1000, static_cast<uint32_t>(period_ms % 1000) * 1000000u);
  times.nackResponseDelay = eprosima::fastrtps::Duration_t(0, 0u);
  times.nackSupressionDuration = eprosima::fastrtps::Duration_t(0, 0u);
}

void apply_heartbeat(fdds::DataReaderQos& qos) {
  if (qos.reliability().kind != fdds::RELIABLE_RELIABILITY_QOS) return;
  qos.reliable_reader_qos().times.heartbeatResponseDelay = eprosima::fastrtps::Duration_t(0, 0u);
}

fdds::DataWriterQos writer_qos(fdds::Publisher& publisher, Channel channel, int heartbeat_ms) {
  fdds::DataWriterQos qos;
  if (publisher.get_datawriter_qos_from_profile(writer_profile_name(channel), qos) !=
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    qos = default_writer_qos(channel);
  }
  // Writer-side content filtering for any number of filtered readers (tools may use DDS-SQL).
  qos.writer_resource_limits().reader_filters_allocation =
      eprosima::fastrtps::ResourceLimitedContainerConfig(0u, std::numeric_limits<size_t>::max(), 1u);
  if (heartbeat_ms > 0) apply_heartbeat(qos, heartbeat_ms);
  return qos;
}

fdds::DataReaderQos reader_qos(fdds::Subscriber& subscriber, Channel channel, int heartbeat_ms) {
  fdds::DataReaderQos qos;
  if (subscriber.get_datareader_qos_from_profile(reader_profile_name(channel), qos) !=
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    qos = default_reader_qos(channel);
  }
  if (heartbeat_ms > 0) apply_heartbeat(qos);
  return qos;
}

}  // namespace isac::dds
