// Several hosts, made by the test itself: three network namespaces ("hosts") on a bridge in a
// fourth, with addresses only they use (10.77.<n>.0/24), and nothing on the host's network. The
// twin runs in one, agents for UAVs 0-2 and 3-4 in the two others, every program with
// ISAC_DDS_TRANSPORT=udp:<its address> (UDPv4 on that interface only, no shared memory) and
// discovery by multicast over the bridge. The episodes equal the in-process runner's for the
// seed; with 20 % of the agents' outgoing UDP dropped (iptables statistic, inside their
// namespaces) they still do (reliable answers are repaired within the deadline), also at 50 %
// and with the heartbeat option (ISAC_DDS_HEARTBEAT_MS). A 5 s cut of one agent's link in a
// real-time run is hovered over, counted and recovered from. With multicast blocked the
// programs meet only through a Fast DDS discovery server (ROS_DISCOVERY_SERVER). The step
// latencies and the recovery time are printed for the record (docs/deploy.md), never
// asserted. Needs root, `ip` and `iptables`; skipped otherwise.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::Process;

// Runs a shell command; its exit status.
int sh(const std::string& command) { return std::system((command + " >/dev/null 2>&1").c_str()); }

// Whether this process may make network namespaces (root with ip and iptables).
bool can_make_namespaces() { return ::geteuid() == 0 && sh("command -v ip") == 0 && sh("command -v iptables") == 0; }

// Three "hosts" (namespaces with one veth each, 10.77.N.1..3/24) on a bridge in a fourth;
// deleted at destruction.
class Hosts {
 public:
  explicit Hosts(int subnet) : prefix_("isac" + std::to_string(::getpid() % 100000) + "-") {
    subnet_ = "10.77." + std::to_string(subnet) + ".";
    ok_ = sh("ip netns add " + ns("br")) == 0 && in("br", "ip link add br0 type bridge") == 0 &&
          in("br", "ip link set br0 up") == 0;
    for (int h = 1; ok_ && h <= 3; ++h) {
      const std::string name = host(h);
      std::string end = name;
      end[0] = 'b';
      ok_ = sh("ip netns add " + ns(name)) == 0 && in(name, "ip link set lo up") == 0 &&
            in("br", "ip link add " + end + " type veth peer name eth0 netns " + ns(name)) == 0 &&
            in("br", "ip link set " + end + " master br0 up") == 0 &&
            in(name, "ip addr add " + address(h) + "/24 dev eth0") == 0 && in(name, "ip link set eth0 up") == 0 &&
            in(name, "ip route add 224.0.0.0/4 dev eth0") == 0;
    }
  }
  ~Hosts() {
    for (const std::string& n : {std::string("br"), host(1), host(2), host(3)}) {
      // What the test started in it and is still alive (e.g. fast-discovery-server, which the
      // `fastdds` wrapper runs as its child), by process id, then the namespace.
      sh("for p in $(ip netns pids " + ns(n) + "); do kill -9 $p; done");
      sh("ip netns delete " + ns(n));
    }
  }
  // Whether every namespace and link was made.
  bool ok() const { return ok_; }
  // Host h's name and address.
  static std::string host(int h) {
    // Not "h" + std::to_string(h): GCC 12 at -O3 warns falsely (-Wrestrict) on that.
    std::string name = std::to_string(h);
    name.insert(name.begin(), 'h');
    return name;
  }
  std::string address(int h) const { return subnet_ + std::to_string(h); }
  // The namespace of `name`.
  std::string ns(const std::string& name) const { return prefix_ + name; }
  // Runs `command` inside namespace `name`; its exit status.
  int in(const std::string& name, const std::string& command) const {
    return sh("ip netns exec " + ns(name) + " " + command);
  }
  // The argv prefix that runs a program in host h with the UDP transport on its address and
  // the extra environment `env` ("NAME=VALUE" each).
  std::vector<std::string> exec_in(int h, const std::vector<std::string>& env = {}) const {
    std::vector<std::string> argv = {"netns", "exec", ns(host(h)), "env", "ISAC_DDS_TRANSPORT=udp:" + address(h)};
    argv.insert(argv.end(), env.begin(), env.end());
    return argv;
  }

 private:
  std::string prefix_, subnet_;
  bool ok_ = false;
};

// Extra environment of the programs of a run, "NAME=VALUE" each.
using Env = std::vector<std::string>;

// Starts `exe` with `args` inside host h with the extra environment `env`.
std::unique_ptr<Process> start_in(const Hosts& hosts, int h, const std::string& exe,
                                  const std::vector<std::string>& args, const std::string& name, const Env& env = {}) {
  std::vector<std::string> all = hosts.exec_in(h, env);
  all.push_back(exe);
  all.insert(all.end(), args.begin(), args.end());
  return std::make_unique<Process>("/usr/sbin/ip", all, name);
}

// The twin's "step latency {...}" line (null when absent).
nlohmann::json step_latency(const std::string& err) {
  const std::string tag = "isac-twin: step latency ";
  std::stringstream lines(err);
  nlohmann::json last = nullptr;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(tag, 0) == 0) last = nlohmann::json::parse(line.substr(tag.size()), nullptr, false);
  }
  return last;
}

// What the twin of a run said: its summary, step latency and counters.
struct Flight {
  nlohmann::json summary, latency, counters;
};

// Plays `episodes` episodes of `config` with seed `seed` across the hosts (twin in host 1,
// agents for UAVs 0-2 in host 2 and 3-4 in host 3), every program with the extra environment
// `env` (the twin also `twin_env`, later entries winning); expects clean exits and no missed
// action.
Flight fly(const Hosts& hosts, const std::string& domain, const std::string& config, int episodes, int seed,
           const Env& env = {}, const Env& twin_env = {}, const std::function<void()>& before_twin = {}) {
  Env for_twin = env;
  for_twin.insert(for_twin.end(), twin_env.begin(), twin_env.end());
  auto first = start_in(hosts, 2, ISAC_AGENT_EXE,
                        {"--policy", "greedy", "--uav", "0,1,2", "--domain", domain, "--once"}, "agent_a", env);
  auto second = start_in(hosts, 3, ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--once"},
                         "agent_b", env);
  if (before_twin) before_twin();
  auto twin = start_in(hosts, 1, ISAC_TWIN_EXE,
                       {"--config", config, "--domain", domain, "--episodes", std::to_string(episodes), "--seed",
                        std::to_string(seed), "--deadline-ms", "60000", "--join-timeout-ms", "60000"},
                       "twin", for_twin);
  EXPECT_EQ(twin->wait(300s), 0) << twin->err();
  EXPECT_EQ(first->wait(30s), 0) << first->err();
  EXPECT_EQ(second->wait(30s), 0) << second->err();
  Flight f{testing::twin_summary(twin->out()), step_latency(twin->err()), testing::twin_counters(twin->err())};
  EXPECT_EQ(f.counters.value("missed_actions", -1), 0) << twin->err();
  return f;
}

// Drops every UDP datagram the agents' hosts (2 and 3) send with probability `percent` %.
void add_loss(const Hosts& hosts, int percent) {
  for (int h : {2, 3}) {
    ASSERT_EQ(hosts.in(Hosts::host(h), "iptables -A OUTPUT -o eth0 -p udp -m statistic --mode random --probability " +
                                           std::to_string(percent / 100.0) + " -j DROP"),
              0);
  }
}

// Removes the loss rules of the agents' hosts.
void remove_loss(const Hosts& hosts) {
  for (int h : {2, 3}) ASSERT_EQ(hosts.in(Hosts::host(h), "iptables -F OUTPUT"), 0);
}

TEST(MultiHostTest, TwinAndAgentsOnThreeHostsFlyAsInProcessAlsoWith20PercentLoss) {
  if (!can_make_namespaces()) GTEST_SKIP() << "needs root, ip and iptables to make network namespaces";
  // The reserved domain id also names the test's subnet: concurrent runs keep apart.
  const int domain = testing::random_domain();
  Hosts hosts(domain);
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces and the bridge";
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  const nlohmann::json expected = testing::in_process(config, "greedy", 2, 9);
  const Flight clean = fly(hosts, std::to_string(domain), config, 2, 9);
  EXPECT_EQ(clean.summary, expected);
  // 20 % of every UDP datagram the agents send is dropped.
  add_loss(hosts, 20);
  const Flight lossy = fly(hosts, std::to_string(domain), config, 2, 9);
  EXPECT_EQ(lossy.summary, expected);
  std::printf("step latency across namespaces: 0 %% loss %s; 20 %% loss %s\n", clean.latency.dump().c_str(),
              lossy.latency.dump().c_str());
}

// 0, 20 and 50 % loss, each with the default heartbeat (100 ms) and with a 10 ms one
// (ISAC_DDS_HEARTBEAT_MS=10 for the twin and the agents): every run still equals the
// in-process one (the 60 s deadline is never reached; with 10 s, one CI run of 50 % loss and
// the default heartbeat missed it once, at the first step, which waits for discovery); the
// latencies are printed (the table of docs/deploy.md). About 2 minutes on 2 busy cores (125 s measured): a CTest of its
// own.
TEST(MultiHostTest, At0To50PercentLossWithAndWithoutA10MsHeartbeatTheyFlyAsInProcess) {
  if (!can_make_namespaces()) GTEST_SKIP() << "needs root, ip and iptables to make network namespaces";
  const int domain = testing::random_domain();
  Hosts hosts(domain);
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces and the bridge";
  // One episode of 100 steps: the run's first step, which waits for the agents to be
  // discovered, is then above the p99 (99th of 100 steps).
  const std::string config = testing::write_config({{"episode", {{"max_steps", 100}}}});
  const nlohmann::json expected = testing::in_process(config, "greedy", 1, 9);
  const Env heartbeat = {"ISAC_DDS_HEARTBEAT_MS=10"};
  std::string report;
  for (const int percent : {0, 20, 50}) {
    remove_loss(hosts);
    if (percent > 0) add_loss(hosts, percent);
    for (const bool with_heartbeat : {false, true}) {
      const Flight f = fly(hosts, std::to_string(domain), config, 1, 9, with_heartbeat ? heartbeat : Env{});
      EXPECT_EQ(f.summary, expected) << percent << " % loss, heartbeat option " << with_heartbeat;
      report += "\n  " + std::to_string(percent) + " % loss, " +
                (with_heartbeat ? "ISAC_DDS_HEARTBEAT_MS=10" : "default heartbeat (100 ms)") + ": " + f.latency.dump() +
                " superseded_actions " + std::to_string(f.counters.value("superseded_actions", -1)) +
                " resent_observations " + std::to_string(f.counters.value("resent_observations", -1));
    }
  }
  std::printf("step latency across namespaces:%s\n", report.c_str());
}

// One state line of `isac monitor` and when the test read it.
struct SeenState {
  nlohmann::json state;
  std::chrono::steady_clock::time_point at;
};

// Reads the new complete lines of `monitor`'s stdout into `seen` (each stamped now).
void read_new_states(const Process& monitor, std::vector<SeenState>& seen, size_t& lines_read) {
  std::stringstream out(monitor.out());
  size_t index = 0;
  for (std::string line; std::getline(out, line); ++index) {
    if (index < lines_read || out.eof()) continue;  // already read, or not yet complete
    seen.push_back({nlohmann::json::parse(line, nullptr, false), std::chrono::steady_clock::now()});
    ++lines_read;
  }
}

// A real-time run (one step per 250 ms, so each step's deadline is 250 ms): 3 s in, all the
// traffic of the agent of UAVs 3 and 4 is dropped for 5 s (iptables DROP in its host), then
// restored. The run completes; only UAVs 3 and 4 miss steps, and only around the cut; the
// twin's missed_actions is the sum of the missed UAV-steps its state samples showed; after
// the first on-time step after the restore every step is on time. What the twin counted and
// the time from the restore to that step are printed.
TEST(MultiHostTest, AFiveSecondLinkCutIsHoveredOverCountedAndRecoveredFrom) {
  if (!can_make_namespaces()) GTEST_SKIP() << "needs root, ip and iptables to make network namespaces";
  const int domain_id = testing::random_domain();
  const std::string domain = std::to_string(domain_id);
  Hosts hosts(domain_id);
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces and the bridge";
  const int max_steps = 64;
  const std::string config = testing::write_config({{"episode", {{"max_steps", max_steps}, {"step_s", 0.25}}}});
  auto monitor = start_in(hosts, 1, ISAC_CLI_EXE, {"monitor", "--domain", domain}, "monitor");
  std::this_thread::sleep_for(1s);  // not needed for correctness: the monitor then sees more steps
  auto first = start_in(hosts, 2, ISAC_AGENT_EXE,
                        {"--policy", "greedy", "--uav", "0,1,2", "--domain", domain, "--once"}, "agent_a");
  auto second = start_in(hosts, 3, ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--once"},
                         "agent_b");
  auto twin = start_in(hosts, 1, ISAC_TWIN_EXE,
                       {"--config", config, "--domain", domain, "--episodes", "1", "--seed", "9", "--realtime",
                        "--deadline-ms", "1000", "--join-timeout-ms", "60000"},
                       "twin");
  std::vector<SeenState> seen;
  size_t lines_read = 0;
  const auto last_step_seen = [&] { return seen.empty() ? -1 : seen.back().state.value("step", -1); };
  // Reads the monitor's new lines until `done` or `limit`.
  const auto poll_until = [&](const std::function<bool()>& done, std::chrono::seconds limit) {
    const auto until = std::chrono::steady_clock::now() + limit;
    while (!done() && std::chrono::steady_clock::now() < until) {
      read_new_states(*monitor, seen, lines_read);
      std::this_thread::sleep_for(10ms);
    }
  };
  poll_until([&] { return last_step_seen() >= 12; }, 90s);
  ASSERT_GE(last_step_seen(), 12) << "the run did not start\n" << twin->err();
  const std::vector<std::string> cut = {"INPUT -i eth0 -j DROP", "OUTPUT -o eth0 -j DROP"};
  for (const std::string& rule : cut) ASSERT_EQ(hosts.in(Hosts::host(3), "iptables -I " + rule), 0);
  const auto cut_at = std::chrono::steady_clock::now();
  poll_until([] { return false; }, 5s);
  for (const std::string& rule : cut) ASSERT_EQ(hosts.in(Hosts::host(3), "iptables -D " + rule), 0);
  const auto restored_at = std::chrono::steady_clock::now();
  poll_until([&] { return !seen.empty() && seen.back().state.value("step", -1) >= max_steps; }, 120s);
  ASSERT_EQ(twin->wait(60s), 0) << twin->err();
  EXPECT_EQ(first->wait(30s), 0) << first->err();
  EXPECT_EQ(second->wait(30s), 0) << second->err();
  read_new_states(*monitor, seen, lines_read);
  const nlohmann::json summary = testing::twin_summary(twin->out());
  const nlohmann::json counters = testing::twin_counters(twin->err());
  ASSERT_TRUE(summary.is_object()) << twin->out();
  EXPECT_EQ(summary.value("episodes", -1), 1) << summary.dump();
  EXPECT_EQ(counters.value("steps", -1), max_steps) << counters.dump();

  // The steps' states (the episode's reset state, step 0, left out): from the first one the
  // monitor saw (it may join a few steps late) every step up to the last, each once (the
  // monitor shares the twin's host: no loss there), long before the cut.
  seen.erase(
      std::remove_if(seen.begin(), seen.end(), [](const SeenState& s) { return s.state.value("step", -1) == 0; }),
      seen.end());
  ASSERT_FALSE(seen.empty());
  const int first_step = seen.front().state.value("step", -1);
  for (size_t i = 0; i < seen.size(); ++i) {
    ASSERT_EQ(seen[i].state.value("step", -1), first_step + static_cast<int>(i)) << "a step's state was not seen";
  }
  ASSERT_EQ(seen.back().state.value("step", -1), max_steps);
  // UAV-steps missed before the first state seen (none: the cut came later).
  const nlohmann::json& first_state = seen.front().state;
  EXPECT_EQ(first_state["counters"].value("missed_actions", -1) - first_state["metrics"].value("missed_actions", -1),
            0);
  int missed_sum = 0, missed_steps = 0, missed_before_cut = 0;
  int recovered = -1;  // index of the first on-time step seen after the restore
  std::vector<int> late_after_recovery;
  for (size_t i = 0; i < seen.size(); ++i) {
    const nlohmann::json& s = seen[i].state;
    const int missed = s["metrics"].value("missed_actions", -1);
    ASSERT_GE(missed, 0) << s.dump();
    missed_sum += missed;
    if (missed > 0) ++missed_steps;
    if (missed > 0 && seen[i].at < cut_at) ++missed_before_cut;
    for (const auto& u : s["uavs"]) {
      if (u.value("id", -1) < 3) {
        EXPECT_TRUE(u.value("agent_answered", false)) << "step " << s["step"] << ": " << u;
      }
    }
    if (recovered >= 0 && missed > 0) late_after_recovery.push_back(s.value("step", -1));
    if (recovered < 0 && seen[i].at > restored_at && missed == 0) recovered = static_cast<int>(i);
  }
  EXPECT_EQ(missed_before_cut, 0);
  // The cut outlasts many 250 ms steps: UAVs 3 and 4 miss at least one whole step.
  EXPECT_GE(missed_sum, 2);
  // The twin's total is exactly the UAV-steps its states showed as missed.
  EXPECT_EQ(counters.value("missed_actions", -1), missed_sum) << counters.dump();
  ASSERT_GE(recovered, 0) << "no on-time step after the restore";
  EXPECT_TRUE(late_after_recovery.empty()) << "late steps after the recovery: " << nlohmann::json(late_after_recovery);
  const double recovery_s = std::chrono::duration<double>(seen[recovered].at - restored_at).count();
  std::printf(
      "5 s cut of UAVs 3-4's link at 250 ms steps: %d UAV-steps missed over %d steps; recovered %.2f s after the "
      "restore (step %d); twin counters %s\n",
      missed_sum, missed_steps, recovery_s, seen[recovered].state.value("step", -1), counters.dump().c_str());
  std::printf("agent of UAVs 3-4:\n%s\n", second->err().c_str());
}

// With multicast dropped in every host (iptables, 224.0.0.0/4 in and out), the twin and the
// agents never meet on their own (the twin hears no action); with a Fast DDS discovery server
// (`fastdds discovery`, in the twin's host) and ROS_DISCOVERY_SERVER set for every program
// they fly as in-process, and `isac monitor` (another client) sees the run's events.
TEST(MultiHostTest, WithMulticastBlockedTheyMeetThroughADiscoveryServer) {
  if (!can_make_namespaces()) GTEST_SKIP() << "needs root, ip and iptables to make network namespaces";
  if (sh("command -v fastdds") != 0) GTEST_SKIP() << "needs fastdds (Debian's fastdds-tools)";
  const int domain_id = testing::random_domain();
  const std::string domain = std::to_string(domain_id);
  Hosts hosts(domain_id);
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces and the bridge";
  for (int h = 1; h <= 3; ++h) {
    ASSERT_EQ(hosts.in(Hosts::host(h), "iptables -A INPUT -d 224.0.0.0/4 -j DROP"), 0);
    ASSERT_EQ(hosts.in(Hosts::host(h), "iptables -A OUTPUT -d 224.0.0.0/4 -j DROP"), 0);
  }
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  {
    // No server: nobody is discovered, every UAV-step is missed.
    auto first =
        start_in(hosts, 2, ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "0,1,2", "--domain", domain}, "agent_a");
    auto second =
        start_in(hosts, 3, ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "3,4", "--domain", domain}, "agent_b");
    auto twin = start_in(hosts, 1, ISAC_TWIN_EXE,
                         {"--config", config, "--domain", domain, "--episodes", "1", "--seed", "9", "--deadline-ms",
                          "100", "--join-timeout-ms", "5000"},
                         "twin");
    ASSERT_EQ(twin->wait(120s), 0) << twin->err();
    const nlohmann::json counters = testing::twin_counters(twin->err());
    EXPECT_EQ(counters.value("received_actions", -1), 0) << counters.dump();
    EXPECT_EQ(counters.value("missed_actions", -1), 5 * 30) << counters.dump();
  }
  const std::string server = hosts.address(1) + ":11811";
  auto discovery = start_in(hosts, 1, "/usr/bin/fastdds",
                            {"discovery", "-i", "0", "-l", hosts.address(1), "-p", "11811"}, "discovery");
  for (int i = 0; i < 100 && hosts.in(Hosts::host(1), "sh -c 'ss -lun | grep -q :11811'") != 0; ++i) {
    std::this_thread::sleep_for(100ms);  // until the server listens (the clients would retry anyway)
  }
  const Env client = {"ROS_DISCOVERY_SERVER=" + server};
  // The monitor (another client, in an agent's host) prints the run's episode events: durable,
  // so they reach it whenever it matches the twin before the twin exits; the state stream is
  // volatile and this 60-step run can be over before the monitor has matched. The twin starts
  // once the monitor has the agents' statuses (it is through discovery), so it meets the twin
  // as the agents do, before the first step (a monitor that matched late saw no event once).
  auto monitor =
      start_in(hosts, 2, ISAC_CLI_EXE, {"monitor", "--domain", domain, "--events", "--agents", "--field", "step"},
               "monitor", client);
  const auto monitor_has_the_agents = [&] {
    for (int i = 0; i < 600; ++i) {
      std::stringstream lines(monitor->out());
      int statuses = 0;
      for (std::string line; std::getline(lines, line);) statuses += line.find("\"agent_status\"") != std::string::npos;
      if (statuses >= 2) return;
      std::this_thread::sleep_for(100ms);
    }
    ADD_FAILURE() << "the monitor did not see the agents through the discovery server in 60 s\n"
                  << monitor->out() << monitor->err();
  };
  // The twin shares its host with the server, which sends to local participants on 127.0.0.1
  // (Fast DDS turns a local address into loopback when loopback is allowed to it): the twin
  // listens on every interface of its host (measured: with udp:<its address> only, the server
  // answered into 127.0.0.1 and the twin never matched the agents).
  const Flight f = fly(hosts, domain, config, 2, 9, client, {"ISAC_DDS_TRANSPORT=udp"}, monitor_has_the_agents);
  EXPECT_EQ(f.summary, testing::in_process(config, "greedy", 2, 9));
  // The twin waited for its episode events to be acknowledged before it exited: they are in.
  monitor->kill(SIGINT);
  EXPECT_EQ(monitor->wait(30s), 0) << monitor->err() << monitor->out() << discovery->out() << discovery->err();
  std::stringstream lines(monitor->out());
  int count = 0;
  for (std::string line; std::getline(lines, line);) count += line.find("\"episode_started\"") != std::string::npos;
  EXPECT_GE(count, 1) << monitor->out();
  std::printf("through the discovery server %s: step latency %s\n", server.c_str(), f.latency.dump().c_str());
  discovery->kill(SIGINT);
  discovery->wait(5s);
}

}  // namespace
}  // namespace isac::twin
