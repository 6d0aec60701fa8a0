// Agents that cannot serve say so (issue 9, section 3), as real processes on loopback: an id
// the scenario does not have is warned about (and --once exits 1 when the run ends); an id
// above the config maximum is a usage error; a checkpoint that does not fit the scenario is
// refused once per run, and the twin and `isac monitor --agents` show the refusal; a second
// agent answering a UAV is detected, counted and told to stop, and the run keeps the first
// agent's answers. Deadlines only bound how long a test can hang.
#include <chrono>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::Process;
using testing::random_domain;
using testing::start_agent;
using testing::start_twin;
using testing::twin_counters;
using testing::twin_summary;

// How many times `needle` occurs in `text`.
int occurrences(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++n;
  return n;
}

// Waits up to `timeout` until `process` has logged `text` to stderr; whether it did.
bool wait_for_log(const Process& process, const std::string& text, std::chrono::seconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (process.err().find(text) == std::string::npos) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(50ms);
  }
  return true;
}

// The JSON objects of a JSON-lines text.
std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(nlohmann::json::parse(line));
  }
  return lines;
}

TEST(AgentFaultTest, UnknownUavIdIsWarnedAndOnceExitsOne) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 20}}}});
  const std::string domain = std::to_string(random_domain());
  auto unknown = start_agent({"--policy", "greedy", "--uav", "9", "--domain", domain, "--once"});
  auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--deadline-ms", "10000",
                          "--join-timeout-ms", "60000"});
  // The twin waits for its UAVs' first answers: the run goes on once the warning is out.
  ASSERT_TRUE(wait_for_log(*unknown, "not in the 5-UAV scenario", 60s)) << unknown->err();
  ASSERT_TRUE(wait_for_log(*twin, "refuses this run", 60s)) << twin->err();
  auto all = start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain, "--once"});
  ASSERT_EQ(twin->wait(150s), 0) << twin->err();
  EXPECT_EQ(all->wait(20s), 0) << all->err();
  // Old code: silent, and never exits (-1 here).
  EXPECT_EQ(unknown->wait(20s), 1) << unknown->err();
  const std::string err = unknown->err();
  EXPECT_EQ(occurrences(err, "UAV id(s) 9 not in the 5-UAV scenario (ids 0..4)"), 1) << err;
  EXPECT_NE(err.find("served none of its UAVs"), std::string::npos) << err;
  // The twin names the agent and what it does not serve.
  EXPECT_NE(twin->err().find("agent isac-agent[9] pid " + std::to_string(unknown->pid()) + " refuses this run"),
            std::string::npos)
      << twin->err();
  EXPECT_EQ(twin_counters(twin->err())["refusing_agents"], 1);
}

TEST(AgentFaultTest, UavIdAboveTheConfigMaximumIsAUsageError) {
  for (const std::string& id : {std::to_string(sim::kMaxUavCount), std::string("1000000"), std::string("0,1000")}) {
    auto agent = start_agent({"--policy", "greedy", "--uav", id, "--domain", "3", "--once"});
    EXPECT_EQ(agent->wait(30s), 2) << id << ": " << agent->err();
    const std::string err = agent->err();
    EXPECT_NE(err.find("--uav "), std::string::npos) << err;
    EXPECT_NE(err.find("expected an id from 0 to " + std::to_string(sim::kMaxUavCount - 1)), std::string::npos) << err;
  }
}

// A second agent of UAV 2 is found, told and dropped (per-UAV or --batched samples).
void second_agent_of_a_uav(const std::vector<std::string>& twin_flags) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  const std::string domain = std::to_string(random_domain());
  // The agent of UAV 2 first (the twin waits for the other UAVs' first answers), then one of all five.
  auto extra = start_agent({"--policy", "greedy", "--uav", "2", "--domain", domain, "--once"});
  std::vector<std::string> twin_args{"--config", config, "--domain",      domain,  "--episodes",        "2",
                                     "--seed",   "5",    "--deadline-ms", "10000", "--join-timeout-ms", "60000"};
  twin_args.insert(twin_args.end(), twin_flags.begin(), twin_flags.end());
  auto twin = start_twin(twin_args);
  ASSERT_TRUE(wait_for_log(*extra, "serving run", 60s)) << extra->err();
  auto all = start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain, "--once"});
  ASSERT_EQ(twin->wait(150s), 0) << twin->err();
  const int all_rc = all->wait(20s), extra_rc = extra->wait(20s);
  const std::string twin_err = twin->err();
  // Detected once, naming the UAV and both agents (by name and pid).
  EXPECT_EQ(occurrences(twin_err, "UAV 2 is answered by two agents: "), 1) << twin_err;
  for (const Process* p : {all.get(), extra.get()}) {
    EXPECT_NE(twin_err.find(" pid " + std::to_string(p->pid()) + " ("), std::string::npos) << twin_err;
  }
  const auto counters = twin_counters(twin_err);
  ASSERT_TRUE(counters.is_object()) << twin_err;
  EXPECT_EQ(counters["second_writers"], 1);
  EXPECT_EQ(counters["missed_actions"], 0);
  // The later agent was told and stopped serving UAV 2 (exit 1 with --once); the first served it throughout.
  EXPECT_EQ(occurrences(all->err(), "UAV 2 is served by another agent (the twin keeps it); no longer serving it"), 1)
      << all->err();
  EXPECT_EQ(extra->err().find("no longer serving it"), std::string::npos) << extra->err();
  EXPECT_EQ(all_rc, 1) << all->err();
  EXPECT_EQ(extra_rc, 0) << extra->err();
  // The episodes are those of one greedy swarm.
  EXPECT_EQ(twin_summary(twin->out()), testing::in_process(config, "greedy", 2, 5));
}

TEST(AgentFaultTest, SecondAgentOfAUavIsDetectedToldAndTheRunKeepsOneAgentsAnswers) { second_agent_of_a_uav({}); }

TEST(AgentFaultTest, SecondAgentOfAUavOfABatchedTwinIsDetectedToldAndDropped) { second_agent_of_a_uav({"--batched"}); }

#ifdef ISAC_TEST_WITH_POLICY
TEST(AgentFaultTest, MisfitCheckpointIsRefusedOncePerRunAndShownByTwinAndMonitor) {
  // A checkpoint trained with 8-value messages; the twin's scenario has 24.
  const std::string train_config =
      testing::write_config({{"comm", {{"message_size", 8}}},
                             {"episode", {{"max_steps", 5}}},
                             {"train", {{"episodes_per_epoch", 5}, {"batch_episodes", 5}, {"epochs", 1}}}});
  const std::string run_dir = testing::temp_path("misfit_run");
  Process train(ISAC_CLI_EXE, {"train", "--config", train_config, "--out", run_dir, "--epochs", "1"}, "train");
  ASSERT_EQ(train.wait(300s), 0) << train.err();
  const std::string config = testing::write_config({{"episode", {{"max_steps", 20}}}});
  const std::string domain = std::to_string(random_domain());
  auto misfit = start_agent({"--checkpoint", run_dir + "/checkpoint.pt", "--uav", "2", "--domain", domain});
  auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--deadline-ms", "100",
                          "--join-timeout-ms", "20000"});
  // The first step waits for the join: the refusal reaches the twin before the run goes on.
  ASSERT_TRUE(wait_for_log(*twin, "refuses this run", 60s)) << twin->err();
  auto others = start_agent({"--policy", "greedy", "--uav", "0,1,3,4", "--domain", domain});
  ASSERT_EQ(twin->wait(150s), 0) << twin->err();
  // The statuses are durable: a monitor started now still sees both agents'.
  Process monitor(ISAC_CLI_EXE, {"monitor", "--domain", domain, "--agents", "--count", "2"}, "monitor");
  ASSERT_EQ(monitor.wait(60s), 0) << "monitor stdout:\n"
                                  << monitor.out() << "\nmonitor stderr:\n"
                                  << monitor.err() << "\nmisfit agent:\n"
                                  << misfit->err() << "\nother agent:\n"
                                  << others->err();
  misfit->kill(SIGTERM);
  others->kill(SIGTERM);
  EXPECT_EQ(misfit->wait(30s), 0);
  EXPECT_EQ(others->wait(30s), 0);
  const std::string err = misfit->err();
  // One line for the run (old code: one per observation), naming the sizes expected and found.
  EXPECT_EQ(occurrences(err, "cannot serve run "), 1) << err;
  EXPECT_NE(err.find("policy.message_size = 8: the scenario has 24"), std::string::npos) << err;
  EXPECT_NE(err.find("the scenario has"), std::string::npos) << err;
  EXPECT_NE(twin->err().find("refuses this run: " + run_dir + "/checkpoint.pt: policy.message_size = 8"),
            std::string::npos)
      << twin->err();
  EXPECT_EQ(twin_counters(twin->err())["refusing_agents"], 1);
  int refused = 0;
  for (const auto& l : json_lines(monitor.out())) {
    ASSERT_TRUE(l.contains("agent_status")) << l;
    const auto& s = l["agent_status"];
    if (s["state"] != "refused") continue;
    ++refused;
    EXPECT_EQ(s["pid"], misfit->pid());
    EXPECT_EQ(s["unserved_uav_ids"], nlohmann::json::array({2}));
    EXPECT_NE(s["reason"].get<std::string>().find("policy.message_size = 8: the scenario has 24"), std::string::npos)
        << s;
  }
  EXPECT_EQ(refused, 1) << monitor.out();
}
#endif

}  // namespace
}  // namespace isac::twin
