// DDS Security end to end with the PKI of scripts/make-dds-pki: a twin and an agent with valid
// identities (from --security, or ISAC_DDS_SECURITY, which the flag overrides) fly and their
// episodes equal the in-process runner's; an agent without an
// identity, and one whose identity comes from another CA, exchange nothing with a secured
// twin (it counts no answer from them, they answer no step); an agent with the read-only
// `viewer` identity cannot create its writers (exit 1 naming the topic), while a monitor with
// it reads isac/state. No wall-clock time is asserted.
#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::Process;
using testing::start_agent;
using testing::start_twin;

// A fresh PKI made by scripts/make-dds-pki in a temp folder; its path.
std::string make_pki(const std::string& stem) {
  const std::string dir = testing::temp_path(stem);
  Process make("/bin/bash", {std::string(ISAC_SOURCE_DIR) + "/scripts/make-dds-pki", dir}, "pki");
  EXPECT_EQ(make.wait(120s), 0) << make.err();
  return dir;
}

// The agent takes its identity from ISAC_DDS_SECURITY (its main reads it); the twin's
// --security flag wins over a variable naming a folder that does not exist.
TEST(SecurityTest, TwinAndAgentWithValidIdentitiesFlyAsInProcess) {
  const std::string pki = make_pki("pki");
  const std::string config = testing::write_config({{"episode", {{"max_steps", 20}}}});
  const std::string domain = std::to_string(testing::random_domain());
  auto agent = std::make_unique<Process>(
      "/usr/bin/env",
      std::vector<std::string>{"ISAC_DDS_SECURITY=" + pki + "/agent", ISAC_AGENT_EXE, "--policy", "greedy", "--uav",
                               "0,1,2,3,4", "--domain", domain, "--once"},
      "agent");
  auto twin = std::make_unique<Process>(
      "/usr/bin/env",
      std::vector<std::string>{"ISAC_DDS_SECURITY=" + pki + "/no-such-identity", ISAC_TWIN_EXE, "--config", config,
                               "--domain", domain, "--episodes", "2", "--seed", "4", "--security", pki + "/twin",
                               "--deadline-ms", "10000", "--join-timeout-ms", "60000"},
      "twin");
  ASSERT_EQ(twin->wait(120s), 0) << twin->err();
  EXPECT_EQ(agent->wait(30s), 0) << agent->err();
  EXPECT_EQ(testing::twin_summary(twin->out()), testing::in_process(config, "greedy", 2, 4));
  EXPECT_EQ(testing::twin_counters(twin->err())["missed_actions"], 0) << twin->err();
}

TEST(SecurityTest, AgentsWithoutAnIdentityOfTheCaGetNothingAndGiveNothing) {
  const std::string pki = make_pki("pki"), other = make_pki("other_pki");
  const std::string config = testing::write_config({{"episode", {{"max_steps", 5}}}});
  const std::string domain = std::to_string(testing::random_domain());
  auto plain = start_agent({"--policy", "greedy", "--uav", "0,1,2", "--domain", domain});
  auto foreign =
      start_agent({"--policy", "greedy", "--uav", "3,4", "--domain", domain, "--security", other + "/agent"});
  auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--security", pki + "/twin",
                          "--deadline-ms", "100", "--join-timeout-ms", "3000"});
  ASSERT_EQ(twin->wait(120s), 0) << twin->err();
  plain->kill(SIGTERM);
  foreign->kill(SIGTERM);
  EXPECT_EQ(plain->wait(30s), 0) << plain->err();
  EXPECT_EQ(foreign->wait(30s), 0) << foreign->err();
  const auto counters = testing::twin_counters(twin->err());
  ASSERT_TRUE(counters.is_object()) << twin->err();
  EXPECT_EQ(counters["received_actions"], 0) << counters;
  EXPECT_EQ(counters["received_messages"], 0) << counters;
  EXPECT_EQ(counters["missed_actions"], 25) << counters;
  for (Process* p : {plain.get(), foreign.get()}) {
    EXPECT_NE(p->err().find("answered 0 steps, 0 episode starts, 0 run(s)"), std::string::npos) << p->err();
  }
}

TEST(SecurityTest, ReadOnlyIdentityCannotPublishAnswersButReadsTheState) {
  const std::string pki = make_pki("pki");
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}, {"step_s", 0.1}}}});
  const std::string domain = std::to_string(testing::random_domain());
  auto viewer_agent =
      start_agent({"--policy", "greedy", "--uav", "0", "--domain", domain, "--security", pki + "/viewer"});
  EXPECT_EQ(viewer_agent->wait(60s), 1) << viewer_agent->err();
  EXPECT_NE(viewer_agent->err().find("cannot create a writer on isac/"), std::string::npos) << viewer_agent->err();
  EXPECT_NE(viewer_agent->err().find("do not allow it"), std::string::npos) << viewer_agent->err();
  // The viewer identity reads the state of a secured run.
  auto agent =
      start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain, "--security", pki + "/agent"});
  auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "3", "--security", pki + "/twin",
                          "--realtime", "--deadline-ms", "10000", "--join-timeout-ms", "60000"});
  Process monitor(ISAC_CLI_EXE,
                  {"monitor", "--domain", domain, "--count", "3", "--field", "step", "--security", pki + "/viewer"},
                  "monitor");
  EXPECT_EQ(monitor.wait(120s), 0) << monitor.err();
  const std::string lines = monitor.out();
  EXPECT_GE(std::count(lines.begin(), lines.end(), '\n'), 3) << lines;
  twin->kill(SIGTERM);
  agent->kill(SIGTERM);
  twin->wait(30s);
  agent->wait(30s);
}

}  // namespace
}  // namespace isac::twin
