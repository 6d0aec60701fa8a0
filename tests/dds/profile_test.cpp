// The XML participant profile as the real programs apply it: isac-twin and isac-agent started
// with FASTRTPS_DEFAULT_PROFILES_FILE pointing at variants of config/qos/isac.xml. A profile
// that turns the builtin transports on is refused by each program's first participant (log
// line; loopback default used, an episode completes); the shipped profile maps no Fast DDS
// shared-memory segment (UDPv4 on loopback only), while a profile that adds the shared-memory
// transport maps them from the first participant on; an agent's writer QoS profile holds on its first participant too
// (a best-effort action writer meets the twin's reliable reader as incompatible). The transports in use are read from
// /proc: the process's mapped files (/dev/shm/fastrtps_*) and its UDP sockets (local addresses of its socket inodes).
// Every profile whitelists only 127.0.0.1. No wall-clock time is asserted.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "services/process/spawn.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;

// Steps per episode of the short scenario these tests play.
constexpr int kShortEpisodeSteps = 10;

// The spawned programs (pid, wait, out/err) are testing::Process of twin_test_util.hpp.
using testing::Process;

// What a process has open for DDS, read from /proc/<pid>.
struct TransportsInUse {
  // Mapped Fast DDS shared-memory files (/dev/shm/fastrtps_*), deduplicated.
  std::set<std::string> shm_files;
  // Local addresses "a.b.c.d:port" of its bound UDP sockets.
  std::set<std::string> udp_addresses;
};

// "0100007F:1CE8" (the /proc/net/udp form, address in host byte order on x86) -> "127.0.0.1:7400".
std::string decode_proc_address(const std::string& hex) {
  const unsigned long ip = std::stoul(hex.substr(0, 8), nullptr, 16);
  const unsigned long port = std::stoul(hex.substr(9), nullptr, 16);
  return std::to_string(ip & 0xff) + "." + std::to_string((ip >> 8) & 0xff) + "." + std::to_string((ip >> 16) & 0xff) +
         "." + std::to_string(ip >> 24) + ":" + std::to_string(port);
}

// The transports process `pid` uses now.
TransportsInUse transports_of(pid_t pid) {
  TransportsInUse in_use;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::ifstream maps(proc + "/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto at = line.find("/dev/shm/fastrtps_");
    if (at != std::string::npos) in_use.shm_files.insert(line.substr(at));
  }
  std::set<std::string> socket_inodes;
  std::error_code ec;
  for (const auto& fd : std::filesystem::directory_iterator(proc + "/fd", ec)) {
    const std::string target = std::filesystem::read_symlink(fd.path(), ec).string();
    if (!ec && target.rfind("socket:[", 0) == 0) socket_inodes.insert(target.substr(8, target.size() - 9));
  }
  std::ifstream udp(proc + "/net/udp");
  std::string line;
  std::getline(udp, line);  // header
  while (std::getline(udp, line)) {
    std::istringstream fields(line);
    std::string slot, local, remote, state, queues, timer, retransmits, uid, timeout, inode;
    fields >> slot >> local >> remote >> state >> queues >> timer >> retransmits >> uid >> timeout >> inode;
    if (socket_inodes.count(inode)) in_use.udp_addresses.insert(decode_proc_address(local));
  }
  return in_use;
}

// Whether `in_use` has a UDP socket bound to 127.0.0.1: a participant's receiver resources,
// opened after all its transports (shared memory included) are registered, so from then on
// its shared-memory segment is mapped if it has that transport.
bool has_loopback_socket(const TransportsInUse& in_use) {
  for (const auto& a : in_use.udp_addresses) {
    if (a.rfind("127.0.0.1:", 0) == 0) return true;
  }
  return false;
}

// The transports of `process` once its participant is up (waits up to 30 s for a loopback
// socket; a failure names what it saw).
TransportsInUse transports_once_up(const Process& process) {
  const pid_t pid = process.pid();
  const auto until = std::chrono::steady_clock::now() + 30s;
  TransportsInUse in_use = transports_of(pid);
  while (!has_loopback_socket(in_use) && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(10ms);
    in_use = transports_of(pid);
  }
  EXPECT_TRUE(has_loopback_socket(in_use)) << "no UDP socket on 127.0.0.1\n" << process.err();
  return in_use;
}

// config/qos/isac.xml with `from` replaced by `to` (which must occur), written to a temp file.
std::string write_profile(const std::string& from, const std::string& to) {
  std::string xml = testing::read_file(std::string(ISAC_CONFIG_DIR) + "/qos/isac.xml");
  const auto at = xml.find(from);
  EXPECT_NE(at, std::string::npos) << "config/qos/isac.xml no longer has " << from;
  if (at != std::string::npos) xml.replace(at, from.size(), to);
  const std::string path = testing::temp_path("profile") + ".xml";
  std::ofstream(path) << xml;
  return path;
}

// Sets FASTRTPS_DEFAULT_PROFILES_FILE for the children started while it lives.
class ProfilesFile {
 public:
  explicit ProfilesFile(const std::string& path) { setenv("FASTRTPS_DEFAULT_PROFILES_FILE", path.c_str(), 1); }
  ~ProfilesFile() { unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE"); }
  ProfilesFile(const ProfilesFile&) = delete;
  ProfilesFile& operator=(const ProfilesFile&) = delete;
};

// What a short run of a twin and one agent (all UAVs) showed.
struct ShortRun {
  int domain = 0;
  TransportsInUse twin, agent;
  std::string twin_err, agent_err;
  nlohmann::json summary, counters;
};

// Plays one short episode with the twin and one agent started with `profile` as their
// profiles file; reads each one's transports while it runs (the twin's before any agent
// exists, the agent's after the twin finished, so both on their first participant).
ShortRun run_with_profile(const std::string& profile) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", kShortEpisodeSteps}}}});
  ShortRun run;
  run.domain = testing::random_domain();
  const std::string domain = std::to_string(run.domain);
  ProfilesFile profiles(profile);
  Process twin(ISAC_TWIN_EXE,
               {"--config", config, "--domain", domain, "--episodes", "1", "--seed", "3", "--deadline-ms", "10000",
                "--join-timeout-ms", "60000"},
               "twin");
  run.twin = transports_once_up(twin);
  Process agent(ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain}, "agent");
  EXPECT_EQ(twin.wait(120s), 0) << twin.err();
  run.agent = transports_once_up(agent);
  agent.kill(SIGTERM);
  EXPECT_EQ(agent.wait(20s), 0) << agent.err();
  run.twin_err = twin.err();
  run.agent_err = agent.err();
  run.summary = testing::twin_summary(twin.out());
  run.counters = testing::twin_counters(run.twin_err);
  return run;
}

// Whether the run played its one episode to the end with every action answered.
void expect_episode_completed(const ShortRun& run) {
  ASSERT_TRUE(run.summary.is_object()) << run.twin_err;
  EXPECT_EQ(run.summary["episodes"], 1);
  EXPECT_EQ(run.summary["per_episode"][0]["steps"], kShortEpisodeSteps);
  ASSERT_TRUE(run.counters.is_object()) << run.twin_err;
  EXPECT_EQ(run.counters["missed_actions"], 0) << run.twin_err << run.agent_err;
}

// Every UDP socket of `in_use` is on 127.0.0.1, or is the discovery multicast receiver of
// `domain` (bound to Fast DDS's group 239.255.0.1 on port 7400 + 250 domain, joined on lo only).
void expect_loopback_udp_only(const TransportsInUse& in_use, int domain, const std::string& who) {
  const std::string discovery = "239.255.0.1:" + std::to_string(7400 + 250 * domain);
  for (const auto& a : in_use.udp_addresses) {
    EXPECT_TRUE(a.rfind("127.0.0.1:", 0) == 0 || a == discovery) << who << " has a UDP socket on " << a;
  }
}

// The refusal line a program logs for a profile with builtin transports on.
constexpr const char* kRefusal = "refusing the XML participant profile: builtin transports are on";

TEST(ParticipantProfileTest, BuiltinTransportsProfileIsRefusedFromTheFirstParticipant) {
  const std::string profile = write_profile("<useBuiltinTransports>false</useBuiltinTransports>",
                                            "<useBuiltinTransports>true</useBuiltinTransports>");
  const ShortRun run = run_with_profile(profile);
  EXPECT_NE(run.twin_err.find(std::string("isac-twin: ") + kRefusal), std::string::npos) << run.twin_err;
  EXPECT_NE(run.agent_err.find(std::string("isac-agent[0,1,2,3,4]: ") + kRefusal), std::string::npos) << run.agent_err;
  expect_episode_completed(run);
  // The loopback default in use: UDP on 127.0.0.1 only, no shared memory.
  EXPECT_TRUE(run.twin.shm_files.empty()) << "the twin maps " << *run.twin.shm_files.begin();
  EXPECT_TRUE(run.agent.shm_files.empty()) << "the agent maps " << *run.agent.shm_files.begin();
  expect_loopback_udp_only(run.twin, run.domain, "the twin");
  expect_loopback_udp_only(run.agent, run.domain, "the agent");
}

TEST(ParticipantProfileTest, ShippedProfileIsUdpOnlyAndAnShmProfileIsUsedFromTheFirstParticipant) {
  // A profile with the shared-memory transport added maps its segments (so the check below
  // can fail) ...
  const std::string with_shm =
      write_profile("<transport_id>isac_udp_loopback</transport_id>\n        </userTransports>",
                    "<transport_id>isac_udp_loopback</transport_id>\n          <transport_id>isac_shm</transport_id>\n"
                    "        </userTransports>");
  const ShortRun shm = run_with_profile(with_shm);
  expect_episode_completed(shm);
  EXPECT_FALSE(shm.twin.shm_files.empty());
  EXPECT_FALSE(shm.agent.shm_files.empty());
  // ... and with the shipped profile neither program maps any.
  const ShortRun udp_only = run_with_profile(std::string(ISAC_CONFIG_DIR) + "/qos/isac.xml");
  expect_episode_completed(udp_only);
  EXPECT_TRUE(udp_only.twin.shm_files.empty()) << "the twin maps " << *udp_only.twin.shm_files.begin();
  EXPECT_TRUE(udp_only.agent.shm_files.empty()) << "the agent maps " << *udp_only.agent.shm_files.begin();
  expect_loopback_udp_only(udp_only.twin, udp_only.domain, "the twin");
  expect_loopback_udp_only(udp_only.agent, udp_only.domain, "the agent");
  EXPECT_EQ(udp_only.twin_err.find("refusing the XML participant profile"), std::string::npos) << udp_only.twin_err;
  EXPECT_EQ(udp_only.agent_err.find("refusing the XML participant profile"), std::string::npos) << udp_only.agent_err;
}

TEST(ParticipantProfileTest, WriterProfilesApplyFromTheFirstParticipant) {
  // The agent's action writer made best effort by its profile; the twin, without one, requests
  // reliable actions: the agent's writer reports the incompatible reader, so its QoS came from
  // the file although it belongs to the agent's first participant.
  const std::string profile = write_profile(
      "<data_writer profile_name=\"isac_action_writer\">\n"
      "      <topic>\n"
      "        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>\n"
      "        <resourceLimitsQos>\n"
      "          <max_samples>1024</max_samples>\n"
      "          <max_instances>1024</max_instances>\n"
      "          <max_samples_per_instance>1</max_samples_per_instance>\n"
      "        </resourceLimitsQos>\n"
      "      </topic>\n"
      "      <qos>\n"
      "        <reliability><kind>RELIABLE</kind></reliability>",
      "<data_writer profile_name=\"isac_action_writer\">\n"
      "      <topic>\n"
      "        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>\n"
      "        <resourceLimitsQos>\n"
      "          <max_samples>1024</max_samples>\n"
      "          <max_instances>1024</max_instances>\n"
      "          <max_samples_per_instance>1</max_samples_per_instance>\n"
      "        </resourceLimitsQos>\n"
      "      </topic>\n"
      "      <qos>\n"
      "        <reliability><kind>BEST_EFFORT</kind></reliability>");
  const std::string config = testing::write_config({{"episode", {{"max_steps", kShortEpisodeSteps}}}});
  const std::string domain = std::to_string(testing::random_domain());
  std::unique_ptr<Process> agent;
  {
    ProfilesFile profiles(profile);
    agent = std::make_unique<Process>(
        ISAC_AGENT_EXE, std::vector<std::string>{"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain},
        "agent");
  }
  Process twin(ISAC_TWIN_EXE,
               {"--config", config, "--domain", domain, "--episodes", "1", "--deadline-ms", "10000",
                "--join-timeout-ms", "60000"},
               "twin");
  const std::string incompatible = "isac/action writer: a reader requested incompatible QoS (reliability)";
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (agent->err().find(incompatible) == std::string::npos && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_NE(agent->err().find(incompatible), std::string::npos) << agent->err() << twin.err();
  agent->kill(SIGTERM);
  EXPECT_EQ(agent->wait(20s), 0) << agent->err();
}

}  // namespace
}  // namespace isac::twin
