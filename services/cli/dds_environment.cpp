#include "services/cli/dds_environment.hpp"

#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "services/dds/participant.hpp"
#include "services/dds/qos.hpp"
#include "services/dds/security.hpp"

namespace isac::cli {

namespace {

// The value of `name` ("" when unset).
std::string variable(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

// Whether `text` is a dotted IPv4 address (four decimal octets up to 255).
bool is_ipv4(const std::string& text) {
  int parts = 0;
  std::stringstream octets(text);
  for (std::string o; std::getline(octets, o, '.'); ++parts) {
    if (o.empty() || o.size() > 3 || o.find_first_not_of("0123456789") != std::string::npos || std::stoi(o) > 255)
      return false;
  }
  return parts == 4 && text.back() != '.';
}

// ISAC_DDS_TRANSPORT parsed.
dds::TransportChoice transport_of(const std::string& text) {
  dds::TransportChoice c;
  if (text.empty() || text == "loopback") return c;
  const auto fail = [&] {
    throw std::runtime_error("ISAC_DDS_TRANSPORT = " + text +
                             ": expected loopback, udp, or udp:ADDRESS[,ADDRESS...] (IPv4 addresses of this host)");
  };
  c.kind = dds::TransportChoice::Kind::kUdp;
  if (text == "udp") return c;
  if (text.rfind("udp:", 0) != 0 || text.size() == 4 || text.back() == ',') fail();
  std::stringstream list(text.substr(4));
  for (std::string a; std::getline(list, a, ',');) {
    if (!is_ipv4(a)) fail();
    c.whitelist.push_back(a);
  }
  return c;
}

// ISAC_DDS_HEARTBEAT_MS parsed (0 when empty).
int heartbeat_of(const std::string& text) {
  if (text.empty()) return 0;
  const bool digits = text.size() <= 5 && text.find_first_not_of("0123456789") == std::string::npos;
  const int value = digits ? std::stoi(text) : -1;
  if (value < dds::kMinHeartbeatMs || value > dds::kMaxHeartbeatMs) {
    throw std::runtime_error("ISAC_DDS_HEARTBEAT_MS = " + text + ": expected an integer number of milliseconds in [" +
                             std::to_string(dds::kMinHeartbeatMs) + ", " + std::to_string(dds::kMaxHeartbeatMs) + "]");
  }
  return value;
}

}  // namespace

dds::DdsSettings dds_settings_from_environment(const std::string& security_dir_flag) {
  dds::DdsSettings s;
  s.transport = transport_of(variable("ISAC_DDS_TRANSPORT"));
  s.heartbeat_ms = heartbeat_of(variable("ISAC_DDS_HEARTBEAT_MS"));
  s.discovery_servers = variable(eprosima::fastdds::rtps::DEFAULT_ROS2_MASTER_URI);
  if (!s.discovery_servers.empty()) {
    try {
      dds::discovery_server_list(s.discovery_servers);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string(eprosima::fastdds::rtps::DEFAULT_ROS2_MASTER_URI) + " = " +
                               s.discovery_servers + ": " + e.what());
    }
  }
  s.allow_network = variable("ISAC_DDS_ALLOW_NETWORK") == "1";
  const bool flag = !security_dir_flag.empty();
  s.security_dir = flag ? security_dir_flag : variable("ISAC_DDS_SECURITY");
  if (!s.security_dir.empty()) {
    try {
      dds::check_security_dir(s.security_dir);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error((flag ? "--security " : "ISAC_DDS_SECURITY = ") + s.security_dir + ": " + e.what());
    }
  }
  return s;
}

}  // namespace isac::cli
