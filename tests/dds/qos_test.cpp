// The DDS contract's configuration: config/qos/isac.xml and the code defaults agree, and
// both keep every participant on this machine (builtin transports off, UDPv4 on 127.0.0.1
// plus shared memory).
#include "services/dds/qos.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <gtest/gtest.h>

#include "services/dds/participant.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
using RC = eprosima::fastrtps::types::ReturnCode_t;

// Loads the shipped profiles once per process.
void load_profiles() {
  static const bool loaded = [] {
    const std::string path = std::string(ISAC_CONFIG_DIR) + "/qos/isac.xml";
    return fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) == RC::RETCODE_OK;
  }();
  ASSERT_TRUE(loaded) << "config/qos/isac.xml did not load";
}

TEST(QosTest, CodeDefaultParticipantIsLoopbackOnly) {
  std::string why;
  EXPECT_TRUE(is_loopback_only(default_participant_qos("x"), &why)) << why;
}

TEST(QosTest, BuiltinTransportsOrOtherInterfacesAreNotLoopbackOnly) {
  fdds::DomainParticipantQos open = fdds::PARTICIPANT_QOS_DEFAULT;
  std::string why;
  EXPECT_FALSE(is_loopback_only(open, &why));
  EXPECT_NE(why.find("builtin"), std::string::npos);
  fdds::DomainParticipantQos wide = default_participant_qos("x");
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = {"192.0.2.2"};
  wide.transport().user_transports.push_back(udp);
  EXPECT_FALSE(is_loopback_only(wide, &why));
  fdds::DomainParticipantQos none = default_participant_qos("x");
  std::static_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(none.transport().user_transports[0])
      ->interfaceWhiteList.clear();
  EXPECT_FALSE(is_loopback_only(none, &why));
}

// DdsSettings::transport: loopback by default (nothing changes), UDP on every interface or
// on the given addresses (no shared memory), applied to a participant QoS; the environment's
// ISAC_DDS_TRANSPORT is parsed in dds_environment_test.cpp.
TEST(QosTest, TransportChoiceIsApplied) {
  const auto udp_of = [](const fdds::DomainParticipantQos& qos) {
    EXPECT_FALSE(qos.transport().use_builtin_transports);
    EXPECT_EQ(qos.transport().user_transports.size(), 1u);
    return std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(
        qos.transport().user_transports.front());
  };
  fdds::DomainParticipantQos qos = default_participant_qos("t");
  apply_transport_choice(qos, TransportChoice{});
  std::string why;
  EXPECT_TRUE(is_loopback_only(qos, &why)) << why;
  apply_transport_choice(qos, TransportChoice{TransportChoice::Kind::kUdp, {}});
  auto udp = udp_of(qos);
  ASSERT_TRUE(udp);
  EXPECT_TRUE(udp->interfaceWhiteList.empty());
  qos = default_participant_qos("t");
  apply_transport_choice(qos, TransportChoice{TransportChoice::Kind::kUdp, {"10.0.0.2", "192.168.1.7"}});
  udp = udp_of(qos);
  ASSERT_TRUE(udp);
  EXPECT_EQ(udp->interfaceWhiteList, (std::vector<std::string>{"10.0.0.2", "192.168.1.7"}));
  // participant_qos applies the settings' choice.
  DdsSettings settings;
  settings.transport = TransportChoice{TransportChoice::Kind::kUdp, {"10.0.0.2"}};
  udp = udp_of(participant_qos("t", false, settings));
  ASSERT_TRUE(udp);
  EXPECT_EQ(udp->interfaceWhiteList, (std::vector<std::string>{"10.0.0.2"}));
}

TEST(QosTest, XmlParticipantProfileIsLoopbackOnlyAndMatchesTheCode) {
  load_profiles();
  fdds::DomainParticipantQos xml;
  ASSERT_EQ(fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile("isac_participant", xml),
            RC::RETCODE_OK);
  std::string why;
  EXPECT_TRUE(is_loopback_only(xml, &why)) << why;
  const auto code = default_participant_qos("x");
  ASSERT_EQ(xml.transport().user_transports.size(), code.transport().user_transports.size());
  EXPECT_EQ(xml.transport().use_builtin_transports, code.transport().use_builtin_transports);
  int udp = 0, shm = 0;
  for (const auto& t : xml.transport().user_transports) {
    udp += std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t) != nullptr;
    shm += std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t) != nullptr;
  }
  EXPECT_EQ(udp, 1);
  // No shared memory (docs/twin.md, "Transport": its stale port mappings lose a restarted peer).
  EXPECT_EQ(shm, 0);
  const auto& xd = xml.wire_protocol().builtin.discovery_config;
  const auto& cd = code.wire_protocol().builtin.discovery_config;
  EXPECT_EQ(xd.leaseDuration, cd.leaseDuration);
  EXPECT_EQ(xd.leaseDuration_announcementperiod, cd.leaseDuration_announcementperiod);
  EXPECT_EQ(cd.leaseDuration.seconds, 10);
  // participant_qos() takes the loaded profile.
  EXPECT_TRUE(is_loopback_only(participant_qos("x", true, DdsSettings{}), &why)) << why;
}

// The parts of an endpoint QoS that the contract fixes.
template <class Qos>
void expect_same(const Qos& xml, const Qos& code, const std::string& what) {
  EXPECT_EQ(xml.reliability().kind, code.reliability().kind) << what;
  EXPECT_EQ(xml.durability().kind, code.durability().kind) << what;
  EXPECT_EQ(xml.history().kind, code.history().kind) << what;
  EXPECT_EQ(xml.history().depth, code.history().depth) << what;
  EXPECT_EQ(xml.resource_limits().max_instances, code.resource_limits().max_instances) << what;
  EXPECT_EQ(xml.resource_limits().max_samples, code.resource_limits().max_samples) << what;
  EXPECT_EQ(xml.resource_limits().max_samples_per_instance, code.resource_limits().max_samples_per_instance) << what;
  EXPECT_EQ(xml.endpoint().history_memory_policy, code.endpoint().history_memory_policy) << what;
}

TEST(QosTest, XmlEndpointProfilesMatchTheCodeDefaults) {
  load_profiles();
  Participant p(ParticipantOptions{isac::twin::testing::random_domain(), "isac-qos-test", false});
  auto* publisher = p.get()->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  auto* subscriber = p.get()->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  for (int i = 0; i < kNumChannels; ++i) {
    const auto c = static_cast<Channel>(i);
    fdds::DataWriterQos w;
    ASSERT_EQ(publisher->get_datawriter_qos_from_profile(writer_profile_name(c), w), RC::RETCODE_OK)
        << writer_profile_name(c);
    const auto cw = default_writer_qos(c);
    expect_same(w, cw, writer_profile_name(c));
    EXPECT_EQ(w.reliable_writer_qos().times.heartbeatPeriod, cw.reliable_writer_qos().times.heartbeatPeriod)
        << writer_profile_name(c);
    EXPECT_EQ(w.reliable_writer_qos().times.nackResponseDelay, cw.reliable_writer_qos().times.nackResponseDelay)
        << writer_profile_name(c);
    EXPECT_EQ(w.reliable_writer_qos().disable_heartbeat_piggyback, cw.reliable_writer_qos().disable_heartbeat_piggyback)
        << writer_profile_name(c);
    fdds::DataReaderQos r;
    ASSERT_EQ(subscriber->get_datareader_qos_from_profile(reader_profile_name(c), r), RC::RETCODE_OK)
        << reader_profile_name(c);
    const auto cr = default_reader_qos(c);
    expect_same(r, cr, reader_profile_name(c));
    EXPECT_EQ(r.reliable_reader_qos().times.heartbeatResponseDelay,
              cr.reliable_reader_qos().times.heartbeatResponseDelay)
        << reader_profile_name(c);
  }
}

// DdsSettings::heartbeat_ms: 0, the writers created keep the profiles' 100 ms heartbeat; set,
// every reliable writer a Participant creates (twin, agents and monitor all use it) has that
// period and zero NACK delays, every reliable reader a zero heartbeat response delay, also
// over a loaded XML profile; best-effort endpoints are untouched; out-of-range values are
// refused naming the field (the environment's ISAC_DDS_HEARTBEAT_MS: dds_environment_test.cpp).
TEST(QosTest, HeartbeatSettingIsAppliedToReliableEndpoints) {
  load_profiles();
  const auto ms = [](const eprosima::fastrtps::Duration_t& d) { return d.seconds * 1000.0 + d.nanosec / 1e6; };
  for (const int period_ms : {0, 10, 2500}) {
    ParticipantOptions options{isac::twin::testing::random_domain(), "isac-heartbeat-test", false};
    options.settings.heartbeat_ms = period_ms;
    Participant p(options);
    for (const Channel c : {Channel::kObservation, Channel::kAction, Channel::kState}) {
      fdds::DataWriter* w = p.writer(c, nullptr);
      fdds::DataReader* r = p.reader(c, nullptr);
      const fdds::DataWriterQos wq = w->get_qos();
      const fdds::DataReaderQos rq = r->get_qos();
      const std::string what = std::string(topic_name(c)) + " with heartbeat_ms " + std::to_string(period_ms);
      if (!channel_spec(c).reliable) {
        EXPECT_EQ(wq.reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS) << what;
        EXPECT_EQ(wq.reliable_writer_qos().times, default_writer_qos(c).reliable_writer_qos().times) << what;
        continue;
      }
      EXPECT_DOUBLE_EQ(ms(wq.reliable_writer_qos().times.heartbeatPeriod),
                       period_ms > 0 ? period_ms : kHeartbeatPeriodMs)
          << what;
      EXPECT_DOUBLE_EQ(ms(wq.reliable_writer_qos().times.nackResponseDelay), 0.0) << what;
      EXPECT_DOUBLE_EQ(ms(wq.reliable_writer_qos().times.nackSupressionDuration), 0.0) << what;
      EXPECT_DOUBLE_EQ(ms(rq.reliable_reader_qos().times.heartbeatResponseDelay), 0.0) << what;
    }
  }
  for (const int bad : {-5, 10001}) {
    DdsSettings settings;
    settings.heartbeat_ms = bad;
    try {
      participant_qos("t", false, settings);
      ADD_FAILURE() << bad << ": accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("heartbeat_ms = " + std::to_string(bad) + ": expected"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("[1, 10000]"), std::string::npos) << e.what();
    }
  }
}

// DdsSettings::discovery_servers: empty, simple discovery; set, the participant QoS is a
// discovery CLIENT of the listed servers (the i-th entry with server id i's GUID prefix); a
// list that does not parse is refused naming the value (the environment's
// ROS_DISCOVERY_SERVER: dds_environment_test.cpp).
TEST(QosTest, DiscoveryServersSettingMakesAClient) {
  using eprosima::fastrtps::rtps::DiscoveryProtocol;
  fdds::DomainParticipantQos qos = default_participant_qos("t");
  apply_discovery_server(qos, "");
  EXPECT_EQ(qos.wire_protocol().builtin.discovery_config.discoveryProtocol, DiscoveryProtocol::SIMPLE);
  DdsSettings settings;
  settings.discovery_servers = "10.0.0.1:11811;10.0.0.2:11900";
  qos = participant_qos("t", false, settings);
  const auto& discovery = qos.wire_protocol().builtin.discovery_config;
  EXPECT_EQ(discovery.discoveryProtocol, DiscoveryProtocol::CLIENT);
  ASSERT_EQ(discovery.m_DiscoveryServers.size(), 2u);
  const auto& first = discovery.m_DiscoveryServers.front();
  ASSERT_FALSE(first.metatrafficUnicastLocatorList.empty());
  EXPECT_EQ(first.metatrafficUnicastLocatorList.begin()->port, 11811u);
  eprosima::fastrtps::rtps::GuidPrefix_t server0;
  ASSERT_TRUE(eprosima::fastrtps::rtps::get_server_client_default_guidPrefix(0, server0));
  EXPECT_EQ(first.guidPrefix, server0);
  qos = default_participant_qos("t");
  try {
    apply_discovery_server(qos, "not an address:port");
    ADD_FAILURE() << "a bad server list was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("discovery servers = not an address:port: expected ADDRESS:PORT"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(discovery_server_list(""), std::invalid_argument);
}

TEST(QosTest, TheStateIsBestEffortAndObservationsReliableKeepLastOne) {
  EXPECT_EQ(default_writer_qos(Channel::kState).reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(default_writer_qos(Channel::kState).history().depth, 1);
  EXPECT_EQ(default_writer_qos(Channel::kObservation).reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(default_writer_qos(Channel::kObservation).history().kind, fdds::KEEP_LAST_HISTORY_QOS);
  EXPECT_EQ(default_writer_qos(Channel::kObservation).history().depth, 1);
  EXPECT_STREQ(topic_name(Channel::kState), "isac/state");
  EXPECT_STREQ(topic_name(Channel::kObservation), "isac/observation");
}

}  // namespace
}  // namespace isac::dds
