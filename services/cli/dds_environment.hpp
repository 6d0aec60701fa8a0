// DdsEnvironment: where a program's main reads the DDS settings of its deployment from the
// environment, the one place that does (libraries take dds::DdsSettings in their options):
//   ISAC_DDS_TRANSPORT     loopback (default), udp, or udp:ADDRESS[,ADDRESS...]
//   ISAC_DDS_HEARTBEAT_MS  reliable writers' heartbeat period, an integer in [1, 10000]
//   ROS_DISCOVERY_SERVER   Fast DDS discovery servers, ADDRESS:PORT[;ADDRESS:PORT...]
//   ISAC_DDS_SECURITY      DDS Security identity folder (a --security DIR flag wins)
//   ISAC_DDS_ALLOW_NETWORK 1: accept an XML participant profile that opens other interfaces
// Unset or empty variables keep the defaults. FASTRTPS_DEFAULT_PROFILES_FILE (and
// FASTDDS_STATISTICS) are Fast DDS's own and read by it.
#pragma once

#include <string>

#include "services/dds/settings.hpp"

namespace isac::cli {

// The DDS settings of this process's environment, with `security_dir_flag` (a program's
// --security DIR; "" = none) in place of ISAC_DDS_SECURITY when given, and the identity folder
// in use checked. Throws std::runtime_error naming the variable (or the flag) and the value
// for anything it does not accept.
dds::DdsSettings dds_settings_from_environment(const std::string& security_dir_flag = "");

}  // namespace isac::cli
