// Several hosts, made by the test itself: three network namespaces ("hosts") on a bridge in a
// fourth, with addresses only they use (10.77.<n>.0/24), and nothing on the host's network. The
// twin runs in one, agents for UAVs 0-2 and 3-4 in the two others, every program with
// ISAC_DDS_TRANSPORT=udp:<its address> (UDPv4 on that interface only, no shared memory) and
// discovery by multicast over the bridge. The episodes equal the in-process runner's for the
// seed; with 20 % of the agents' outgoing UDP dropped (iptables statistic, inside their
// namespaces) they still do (reliable answers are repaired within the deadline). The step
// latencies at 0 % and 20 % loss are printed for the record, not asserted. Needs root, `ip`
// and `iptables`; skipped otherwise.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/twin/twin_test_util.hpp"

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
    for (const std::string& n : {std::string("br"), host(1), host(2), host(3)}) sh("ip netns delete " + ns(n));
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
  // The argv prefix that runs a program in host h with the UDP transport on its address.
  std::vector<std::string> exec_in(int h) const {
    return {"netns", "exec", ns(host(h)), "env", "ISAC_DDS_TRANSPORT=udp:" + address(h)};
  }

 private:
  std::string prefix_, subnet_;
  bool ok_ = false;
};

// Starts `exe` with `args` inside host h.
std::unique_ptr<Process> start_in(const Hosts& hosts, int h, const std::string& exe,
                                  const std::vector<std::string>& args, const std::string& name) {
  std::vector<std::string> all = hosts.exec_in(h);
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

// Plays `episodes` episodes of `config` with seed `seed` across the hosts; the twin's summary
// and step latency.
std::pair<nlohmann::json, nlohmann::json> fly(const Hosts& hosts, const std::string& domain, const std::string& config,
                                              int episodes, int seed) {
  auto first = start_in(hosts, 2, ISAC_AGENT_EXE,
                        {"--policy", "greedy", "--uav", "0,1,2", "--domain", domain, "--once"}, "agent_a");
  auto second = start_in(hosts, 3, ISAC_AGENT_EXE, {"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--once"},
                         "agent_b");
  auto twin = start_in(hosts, 1, ISAC_TWIN_EXE,
                       {"--config", config, "--domain", domain, "--episodes", std::to_string(episodes), "--seed",
                        std::to_string(seed), "--deadline-ms", "10000", "--join-timeout-ms", "60000"},
                       "twin");
  EXPECT_EQ(twin->wait(300s), 0) << twin->err();
  EXPECT_EQ(first->wait(30s), 0) << first->err();
  EXPECT_EQ(second->wait(30s), 0) << second->err();
  const auto counters = testing::twin_counters(twin->err());
  EXPECT_EQ(counters.value("missed_actions", -1), 0) << twin->err();
  return {testing::twin_summary(twin->out()), step_latency(twin->err())};
}

TEST(MultiHostTest, TwinAndAgentsOnThreeHostsFlyAsInProcessAlsoWith20PercentLoss) {
  if (!can_make_namespaces()) GTEST_SKIP() << "needs root, ip and iptables to make network namespaces";
  // The reserved domain id also names the test's subnet: concurrent runs keep apart.
  const int domain = testing::random_domain();
  Hosts hosts(domain);
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces and the bridge";
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  const nlohmann::json expected = testing::in_process(config, "greedy", 2, 9);
  const auto [clean, clean_latency] = fly(hosts, std::to_string(domain), config, 2, 9);
  EXPECT_EQ(clean, expected);
  // 20 % of every UDP datagram the agents send is dropped.
  for (int h : {2, 3}) {
    ASSERT_EQ(hosts.in(Hosts::host(h),
                       "iptables -A OUTPUT -o eth0 -p udp -m statistic --mode random --probability 0.2 -j DROP"),
              0);
  }
  const auto [lossy, lossy_latency] = fly(hosts, std::to_string(domain), config, 2, 9);
  EXPECT_EQ(lossy, expected);
  std::printf("step latency across namespaces: 0 %% loss %s; 20 %% loss %s\n", clean_latency.dump().c_str(),
              lossy_latency.dump().c_str());
}

}  // namespace
}  // namespace isac::twin
