// A long-running twin does not grow: 100,000 fast lockstep steps (2 UAVs, 2 targets, one
// scripted agent) with the twin's resident memory sampled after warm-up (step 10,000) and
// near the end (step 90,000). Keeping every step's timings (three doubles a step, the twin
// before its fixed histograms) grows it by about 2 MB over those 80,000 steps; the bound is
// half of that.
#include <chrono>

#include <gtest/gtest.h>

#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::random_domain;
using testing::resident_kb;
using testing::start_agent;
using testing::start_twin;
using testing::StateProbe;
using testing::write_config;

TEST(TwinMemoryTest, ResidentMemoryStaysFlatOverALongRun) {
  constexpr long kWarmupSteps = 10000, kLateSteps = 90000, kBoundKb = 1024;
  const std::string config =
      write_config({{"uav", {{"count", 2}}}, {"targets", {{"count", 2}}}, {"episode", {{"max_steps", 1000}}}});
  const int domain = random_domain();
  StateProbe probe(domain);
  auto twin = start_twin({"--config", config, "--domain", std::to_string(domain), "--episodes", "100", "--seed", "3"});
  auto agent = start_agent({"--policy", "greedy", "--uav", "0,1", "--domain", std::to_string(domain), "--once"});
  auto steps_reach = [&](long n) {
    return probe.wait_for([n](const isac::msg::ScenarioState& s) { return s.counters().steps() >= uint64_t(n); }, 300s);
  };
  ASSERT_TRUE(steps_reach(kWarmupSteps)) << twin->err();
  const long warm_kb = resident_kb(twin->pid());
  ASSERT_TRUE(steps_reach(kLateSteps)) << twin->err();
  const long late_kb = resident_kb(twin->pid());
  ASSERT_GT(warm_kb, 0);
  ASSERT_GT(late_kb, 0);
  EXPECT_LT(late_kb - warm_kb, kBoundKb) << "VmRSS " << warm_kb << " kB at step " << kWarmupSteps << ", " << late_kb
                                         << " kB at step " << kLateSteps;
  EXPECT_EQ(twin->wait(300s), 0) << twin->err();
  EXPECT_EQ(agent->wait(60s), 0) << agent->err();
}

}  // namespace
}  // namespace isac::twin
