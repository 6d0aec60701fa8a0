// The DDS settings a program's main reads from the environment (services/cli/dds_environment):
// each variable parsed into dds::DdsSettings, a bad value refused naming the variable, the
// --security flag winning over ISAC_DDS_SECURITY; and the libraries themselves ignoring those
// variables (a Participant made with default settings stays on loopback with the profiles'
// heartbeat and no security whatever the environment says). The programs reading them are
// shown by the multi-host and security tests, which set them for real processes.
#include "services/cli/dds_environment.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <gtest/gtest.h>

#include "services/dds/participant.hpp"
#include "services/dds/security.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::cli {
namespace {

namespace fdds = eprosima::fastdds::dds;
using dds::TransportChoice;

// Sets (or, with nullopt, unsets) an environment variable for a scope; restores it after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::optional<std::string>& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      ::setenv(name, value->c_str(), 1);
    } else {
      ::unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// The message of the std::runtime_error that dds_settings_from_environment(flag) throws ("" when none).
std::string refusal(const std::string& flag = "") {
  try {
    dds_settings_from_environment(flag);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// A folder with every file of an identity (empty files: only their presence is checked here).
std::string fake_identity(const std::string& stem) {
  const std::string dir = twin::testing::temp_path(stem);
  std::filesystem::create_directories(dir);
  for (const std::string& name : dds::security_files()) std::ofstream(dir + "/" + name) << "x";
  return dir;
}

TEST(DdsEnvironmentTest, NothingSetGivesTheDefaults) {
  ScopedEnv t("ISAC_DDS_TRANSPORT", std::nullopt), h("ISAC_DDS_HEARTBEAT_MS", ""),
      d("ROS_DISCOVERY_SERVER", std::nullopt), s("ISAC_DDS_SECURITY", ""), a("ISAC_DDS_ALLOW_NETWORK", std::nullopt);
  const dds::DdsSettings settings = dds_settings_from_environment();
  EXPECT_EQ(settings.transport.kind, TransportChoice::Kind::kLoopback);
  EXPECT_EQ(settings.heartbeat_ms, 0);
  EXPECT_EQ(settings.discovery_servers, "");
  EXPECT_EQ(settings.security_dir, "");
  EXPECT_FALSE(settings.allow_network);
}

// ISAC_DDS_TRANSPORT: loopback, udp (every interface) or udp:ADDRESS[,ADDRESS...]; anything
// else names the variable and the value.
TEST(DdsEnvironmentTest, TransportFromIsacDdsTransport) {
  {
    ScopedEnv t("ISAC_DDS_TRANSPORT", "loopback");
    EXPECT_EQ(dds_settings_from_environment().transport.kind, TransportChoice::Kind::kLoopback);
  }
  {
    ScopedEnv t("ISAC_DDS_TRANSPORT", "udp");
    const TransportChoice c = dds_settings_from_environment().transport;
    EXPECT_EQ(c.kind, TransportChoice::Kind::kUdp);
    EXPECT_TRUE(c.whitelist.empty());
  }
  {
    ScopedEnv t("ISAC_DDS_TRANSPORT", "udp:10.0.0.2,192.168.1.7");
    const TransportChoice c = dds_settings_from_environment().transport;
    EXPECT_EQ(c.kind, TransportChoice::Kind::kUdp);
    EXPECT_EQ(c.whitelist, (std::vector<std::string>{"10.0.0.2", "192.168.1.7"}));
  }
  for (const char* bad :
       {"tcp", "udp:", "udp:10.0.0", "udp:10.0.0.256", "udp:a.b.c.d", "udp:10.0.0.1,", "udp:10.0.0.1.", "udp:1,,2"}) {
    ScopedEnv t("ISAC_DDS_TRANSPORT", bad);
    const std::string what = refusal();
    EXPECT_NE(
        what.find("ISAC_DDS_TRANSPORT = " + std::string(bad) + ": expected loopback, udp, or udp:ADDRESS[,ADDRESS...]"),
        std::string::npos)
        << bad << ": " << what;
  }
}

// ISAC_DDS_HEARTBEAT_MS: an integer in [1, 10000]; empty = the profiles' period.
TEST(DdsEnvironmentTest, HeartbeatFromIsacDdsHeartbeatMs) {
  for (const int period_ms : {1, 10, 2500, 10000}) {
    ScopedEnv h("ISAC_DDS_HEARTBEAT_MS", std::to_string(period_ms));
    EXPECT_EQ(dds_settings_from_environment().heartbeat_ms, period_ms);
  }
  for (const char* bad : {"0", "10001", "-5", "10ms", "1e3", " 10", "999999999999"}) {
    ScopedEnv h("ISAC_DDS_HEARTBEAT_MS", bad);
    const std::string what = refusal();
    EXPECT_NE(what.find("ISAC_DDS_HEARTBEAT_MS = " + std::string(bad) + ": expected"), std::string::npos)
        << bad << ": " << what;
    EXPECT_NE(what.find("[1, 10000]"), std::string::npos) << what;
  }
}

// ROS_DISCOVERY_SERVER: kept as given when it parses (the participant makes itself a client of
// it); a value that does not parse names the variable.
TEST(DdsEnvironmentTest, DiscoveryServersFromRosDiscoveryServer) {
  {
    ScopedEnv d("ROS_DISCOVERY_SERVER", "10.0.0.1:11811;10.0.0.2:11900");
    const dds::DdsSettings settings = dds_settings_from_environment();
    EXPECT_EQ(settings.discovery_servers, "10.0.0.1:11811;10.0.0.2:11900");
    const auto qos = dds::participant_qos("t", false, settings);
    EXPECT_EQ(qos.wire_protocol().builtin.discovery_config.discoveryProtocol,
              eprosima::fastrtps::rtps::DiscoveryProtocol::CLIENT);
  }
  ScopedEnv d("ROS_DISCOVERY_SERVER", "not an address:port");
  const std::string what = refusal();
  EXPECT_NE(what.find("ROS_DISCOVERY_SERVER = not an address:port: expected"), std::string::npos) << what;
}

// ISAC_DDS_SECURITY names the identity folder; a --security flag wins over it; a folder with a
// missing file is refused naming where it came from and the file.
TEST(DdsEnvironmentTest, SecurityFromIsacDdsSecurityAndTheFlagWins) {
  const std::string env_dir = fake_identity("env_identity"), flag_dir = fake_identity("flag_identity");
  {
    ScopedEnv s("ISAC_DDS_SECURITY", env_dir);
    EXPECT_EQ(dds_settings_from_environment().security_dir, env_dir);
    EXPECT_EQ(dds_settings_from_environment(flag_dir).security_dir, flag_dir);
  }
  const std::string missing = twin::testing::temp_path("no_identity");
  {
    ScopedEnv s("ISAC_DDS_SECURITY", missing);
    const std::string what = refusal();
    EXPECT_NE(what.find("ISAC_DDS_SECURITY = " + missing + ": " + missing + "/identity_ca.pem is missing"),
              std::string::npos)
        << what;
    // The flag wins: the variable's bad folder is not even looked at.
    EXPECT_EQ(dds_settings_from_environment(flag_dir).security_dir, flag_dir);
  }
  ScopedEnv s("ISAC_DDS_SECURITY", std::nullopt);
  std::filesystem::remove(flag_dir + "/key.pem");
  const std::string what = refusal(flag_dir);
  EXPECT_NE(what.find("--security " + flag_dir + ": " + flag_dir + "/key.pem is missing"), std::string::npos) << what;
}

// ISAC_DDS_ALLOW_NETWORK: exactly "1" allows an XML profile that opens other interfaces.
TEST(DdsEnvironmentTest, AllowNetworkFromIsacDdsAllowNetwork) {
  for (const auto& [value, allowed] :
       std::vector<std::pair<std::string, bool>>{{"1", true}, {"0", false}, {"", false}, {"yes", false}}) {
    ScopedEnv a("ISAC_DDS_ALLOW_NETWORK", value);
    EXPECT_EQ(dds_settings_from_environment().allow_network, allowed) << value;
  }
}

// The libraries read none of the variables: with all of them set, a Participant with default
// options stays on loopback with the profiles' heartbeat (100 ms) and without security, and
// the participant QoS of default settings is a loopback-only simple-discovery one.
TEST(DdsEnvironmentTest, LibrariesIgnoreTheEnvironment) {
  ScopedEnv t("ISAC_DDS_TRANSPORT", "udp"), h("ISAC_DDS_HEARTBEAT_MS", "10"),
      s("ISAC_DDS_SECURITY", twin::testing::temp_path("no_identity")), a("ISAC_DDS_ALLOW_NETWORK", "1");
  {
    // Fast DDS itself reads ROS_DISCOVERY_SERVER when it creates a participant: only the QoS here.
    ScopedEnv d("ROS_DISCOVERY_SERVER", "10.0.0.1:11811");
    const auto qos = dds::participant_qos("t", false, dds::DdsSettings{});
    std::string why;
    EXPECT_TRUE(dds::is_loopback_only(qos, &why)) << why;
    EXPECT_EQ(qos.wire_protocol().builtin.discovery_config.discoveryProtocol,
              eprosima::fastrtps::rtps::DiscoveryProtocol::SIMPLE);
    for (const auto& p : qos.properties().properties()) EXPECT_EQ(p.name().rfind("dds.sec.", 0), std::string::npos);
  }
  dds::Participant p(dds::ParticipantOptions{twin::testing::random_domain(), "isac-env-test", false});
  const fdds::DataWriterQos wq = p.writer(dds::Channel::kObservation, nullptr)->get_qos();
  const auto& period = wq.reliable_writer_qos().times.heartbeatPeriod;
  EXPECT_DOUBLE_EQ(period.seconds * 1000.0 + period.nanosec / 1e6, dds::kHeartbeatPeriodMs);
}

}  // namespace
}  // namespace isac::cli
