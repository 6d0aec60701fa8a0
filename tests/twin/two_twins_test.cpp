// Reliability of the twin on a shared domain (issue 9 §1, §6): a second twin refuses a domain
// where a twin runs, naming the other run; agents keep serving their run while another
// twin's observations arrive, and count them; the twin's answer counters account for every
// answer a writer wrote (received = accepted + rejected + stale; received + superseded =
// written). Every test uses fresh random domain ids; no wall-clock time is asserted.
#include <chrono>
#include <iostream>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::in_process;
using testing::Process;
using testing::random_domain;
using testing::start_agent;
using testing::start_twin;
using testing::twin_counters;
using testing::twin_summary;

// The number N of an agent's exit line "...; N observations of other runs ignored" (-1 when absent).
long foreign_observations(const std::string& err) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex("; (\\d+) observations of other runs ignored"))) return -1;
  return std::stol(m[1]);
}

// A twin waiting for its agents holds the domain: a second twin exits 1 naming its run id,
// label and seed and suggesting another --domain; the first run is then played unharmed.
TEST(TwoTwinsTest, SecondTwinOnADomainExitsOneNamingTheFirst) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  const int domain_id = random_domain();
  const std::string domain = std::to_string(domain_id);
  testing::StateProbe probe(domain_id);
  auto first = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--seed", "7", "--label", "first",
                           "--deadline-ms", "10000", "--join-timeout-ms", "60000"});
  uint64_t first_run = 0;
  ASSERT_TRUE(probe.wait_for(
      [&](const auto& s) {
        first_run = s.run_id();
        return true;
      },
      60s))
      << first->err();
  auto second = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--seed", "9", "--label",
                            "second", "--deadline-ms", "20", "--join-timeout-ms", "0"});
  ASSERT_EQ(second->wait(60s), 1) << second->err();
  const std::string why = second->err();
  EXPECT_NE(why.find("run " + std::to_string(first_run)), std::string::npos) << why;
  EXPECT_NE(why.find("label first"), std::string::npos) << why;
  EXPECT_NE(why.find("seed 7"), std::string::npos) << why;
  EXPECT_NE(why.find("another --domain"), std::string::npos) << why;
  EXPECT_TRUE(twin_summary(second->out()).is_null()) << second->out();
  auto agent = start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain, "--once"});
  ASSERT_EQ(first->wait(120s), 0) << first->err();
  nlohmann::json played = twin_summary(first->out());
  ASSERT_TRUE(played.is_object()) << first->out();
  EXPECT_EQ(played["policy"], "first");
  played["policy"] = "dds";
  EXPECT_EQ(played, in_process(config, "greedy", 1, 7)) << first->err() << agent->err();
  EXPECT_EQ(twin_counters(first->err())["foreign_twins"], 0) << first->err();
  EXPECT_EQ(agent->wait(20s), 0) << agent->err();
}

// A second twin that skips the check (--discovery-ms 0) appears while the first runs: both
// twins log and count each other, the agents ignore (and count) its observations and keep
// serving the first run, whose episodes equal the in-process ones.
TEST(TwoTwinsTest, AgentsKeepServingTheirRunWhenAnotherTwinAppears) {
  // Real time with 0.2 s steps: the first run lasts 8 s, long enough to overlap the second.
  const std::string config = testing::write_config({{"episode", {{"max_steps", 20}, {"step_s", 0.2}}}});
  const int domain_id = random_domain();
  const std::string domain = std::to_string(domain_id);
  testing::StateProbe probe(domain_id);
  auto a = start_agent({"--policy", "greedy", "--uav", "0,1,2", "--domain", domain, "--once"});
  auto b = start_agent({"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--once"});
  auto first = start_twin({"--config", config, "--domain", domain, "--episodes", "2", "--seed", "7", "--realtime",
                           "--deadline-ms", "10000", "--join-timeout-ms", "60000"});
  uint64_t first_run = 0;
  ASSERT_TRUE(probe.wait_for(
      [&](const auto& s) {
        first_run = s.run_id();
        return s.step() >= 2;
      },
      60s))
      << first->err();
  auto intruder = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--seed", "9", "--realtime",
                              "--discovery-ms", "0", "--deadline-ms", "20", "--join-timeout-ms", "0"});
  ASSERT_EQ(intruder->wait(60s), 0) << intruder->err();
  ASSERT_EQ(first->wait(120s), 0) << first->err();
  EXPECT_EQ(twin_summary(first->out()), in_process(config, "greedy", 2, 7)) << first->err() << a->err() << b->err();
  const auto served = twin_counters(first->err()), ignored = twin_counters(intruder->err());
  EXPECT_EQ(served["missed_actions"], 0) << first->err();
  EXPECT_EQ(served["foreign_twins"], 1) << first->err();
  EXPECT_NE(first->err().find("another twin's run"), std::string::npos) << first->err();
  EXPECT_EQ(ignored["foreign_twins"], 1) << intruder->err();
  EXPECT_NE(intruder->err().find("run " + std::to_string(first_run)), std::string::npos) << intruder->err();
  EXPECT_EQ(ignored["accepted_actions"], 0) << intruder->err();
  EXPECT_EQ(ignored["missed_actions"], 20 * 5) << intruder->err();
  for (auto* agent : {a.get(), b.get()}) {
    EXPECT_EQ(agent->wait(20s), 0) << agent->err();
    EXPECT_NE(agent->err().find("1 run(s)"), std::string::npos) << agent->err();
    EXPECT_GT(foreign_observations(agent->err()), 0) << agent->err();
  }
}

// A writer that bursts answers faster than the twin takes them (KEEP_LAST 1 per UAV): every
// answer written after the first one taken is either received (accepted, rejected or stale)
// or counted superseded.
TEST(TwinCountersTest, EveryAnswerWrittenIsReceivedOrSuperseded) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 60}, {"step_s", 0.05}}}});
  const int domain_id = random_domain();
  testing::StateProbe probe(domain_id);
  auto twin = start_twin({"--config", config, "--domain", std::to_string(domain_id), "--episodes", "1", "--realtime",
                          "--deadline-ms", "20", "--join-timeout-ms", "0"});
  testing::AnswerPublisher burst(domain_id);
  ASSERT_TRUE(burst.wait_matched(30s)) << twin->err();
  ASSERT_TRUE(probe.wait_for([](const auto& s) { return s.step() >= 1; }, 30s)) << twin->err();
  // The first sample of each writer starts its count: wait until the twin has it.
  const std::vector<float> valid(24, 0.0f);
  burst.action(0, 0, -1, 12345);
  burst.message(0, valid, 12345);
  ASSERT_TRUE(probe.wait_for(
      [](const auto& s) { return s.counters().received_actions() >= 1 && s.counters().received_messages() >= 1; }, 30s))
      << twin->err();
  // Bursts over two instances, every 7th malformed (rejected), the rest for another run (stale).
  const int burst_size = 400;
  std::vector<float> with_nan = valid;
  with_nan[3] = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < burst_size; ++i) {
    burst.action(i % 2, i % 7 == 0 ? 12 : 0, -1, 12345);
    burst.message(i % 2, i % 7 == 0 ? with_nan : valid, 12345);
  }
  burst.flush();
  const uint64_t written = 1 + burst_size;
  ASSERT_TRUE(probe.wait_for(
      [&](const auto& s) {
        const auto& c = s.counters();
        return c.received_actions() + c.superseded_actions() >= written &&
               c.received_messages() + c.superseded_messages() >= written;
      },
      30s))
      << twin->err();
  ASSERT_EQ(twin->wait(60s), 0) << twin->err();
  const auto c = twin_counters(twin->err());
  ASSERT_TRUE(c.is_object()) << twin->err();
  std::cout << "counters after the bursts: " << c.dump() << std::endl;
  for (const std::string kind : {"actions", "messages"}) {
    const uint64_t received = c["received_" + kind], superseded = c["superseded_" + kind];
    EXPECT_EQ(received, c["accepted_" + kind].get<uint64_t>() + c["rejected_" + kind].get<uint64_t>() +
                            c["stale_" + kind].get<uint64_t>())
        << kind << " " << c.dump();
    EXPECT_EQ(received + superseded, written) << kind << " " << c.dump();
    EXPECT_EQ(c["accepted_" + kind], 0) << kind;
    EXPECT_GT(c["rejected_" + kind].get<uint64_t>(), 0u) << kind << " " << c.dump();
  }
}

}  // namespace
}  // namespace isac::twin
