// DDS settings: a deployment's process-wide DDS choices as plain values (transports, the
// reliable writers' heartbeat, discovery servers, DDS Security, the XML profile rule). Each
// program's main fills them (services/cli/dds_environment reads ISAC_DDS_* and
// ROS_DISCOVERY_SERVER) and hands them down in its options to ParticipantOptions::settings;
// no library reads the environment. The defaults keep a participant on loopback, without
// security. No Fast DDS types here, so that option structs can hold them.
#pragma once

#include <string>
#include <vector>

namespace isac::dds {

// The transports of a participant: `loopback` (the default: UDPv4 on 127.0.0.1, or the loaded
// XML profile's) or UDPv4 without shared memory on every interface (containers, several hosts)
// or on given interfaces only. Discovery is then multicast on those interfaces, or a Fast DDS
// discovery server (DdsSettings::discovery_servers).
struct TransportChoice {
  enum class Kind { kLoopback, kUdp };
  Kind kind = Kind::kLoopback;
  // kUdp: the interface addresses (empty = every interface).
  std::vector<std::string> whitelist;
};

// What a deployment chose for every participant of a program.
struct DdsSettings {
  // The transports (ISAC_DDS_TRANSPORT).
  TransportChoice transport;
  // Heartbeat period of every reliable writer (ms, in [kMinHeartbeatMs, kMaxHeartbeatMs] of
  // qos.hpp), with zero repair delays; 0 = the profiles' period (ISAC_DDS_HEARTBEAT_MS).
  int heartbeat_ms = 0;
  // Fast DDS discovery servers, "ADDR:PORT[;ADDR:PORT...]" (the i-th the server of
  // `fastdds discovery -i i`); "" = simple discovery (ROS_DISCOVERY_SERVER).
  std::string discovery_servers;
  // DDS Security identity folder (security.hpp); "" = security off (--security, ISAC_DDS_SECURITY).
  std::string security_dir;
  // Accept a loaded XML participant profile that opens other interfaces than loopback
  // (ISAC_DDS_ALLOW_NETWORK=1); otherwise such a profile is refused for the loopback default.
  bool allow_network = false;
};

}  // namespace isac::dds
