// RunTracker (agents/uav/run_tracker.hpp): which run an agent serves, with the clock driven by
// the test. A paused run is waited for however long; a stopping, finished or gone run is left
// at once; a running (or unannounced) run is left only after the silence.
#include "agents/uav/run_tracker.hpp"

#include <chrono>

#include <gtest/gtest.h>

namespace isac::uav {
namespace {

using namespace std::chrono_literals;
using Clock = RunTracker::Clock;

const Clock::time_point t0{};

TEST(RunTrackerTest, TheFirstRunIsServedAndAnotherWaitsWhileItIsHeard) {
  RunTracker runs(3s);
  EXPECT_EQ(runs.current(), 0u);
  EXPECT_TRUE(runs.may_serve(7, t0));
  runs.enter(7, t0);
  EXPECT_EQ(runs.current(), 7u);
  EXPECT_FALSE(runs.may_serve(8, t0 + 1s));
  // Heard at 2.5 s: the silence counts from there.
  EXPECT_TRUE(runs.may_serve(7, t0 + 2500ms));
  EXPECT_FALSE(runs.may_serve(8, t0 + 5s));
  EXPECT_TRUE(runs.may_serve(8, t0 + 5500ms));
}

TEST(RunTrackerTest, APausedRunIsNeverLeftBySilence) {
  RunTracker runs(3s);
  runs.enter(7, t0);
  runs.set_mode(7, RunMode::kPaused);
  EXPECT_FALSE(runs.may_serve(8, t0 + 1h));
  EXPECT_FALSE(runs.current_over(t0 + 24h));
  // Resumed: the silence rule holds again (from the last observation heard).
  runs.set_mode(7, RunMode::kRunning);
  EXPECT_TRUE(runs.may_serve(8, t0 + 1h));
}

TEST(RunTrackerTest, AStoppingGoneOrFinishedRunIsLeftAtOnce) {
  for (int how = 0; how < 3; ++how) {
    RunTracker runs(3s);
    runs.enter(7, t0);
    runs.set_mode(7, RunMode::kPaused);
    EXPECT_FALSE(runs.may_serve(8, t0 + 1ms)) << how;
    if (how == 0) runs.set_mode(7, RunMode::kStopping);
    if (how == 1) runs.set_mode(7, RunMode::kGone);
    if (how == 2) runs.finished(7);
    EXPECT_TRUE(runs.may_serve(8, t0 + 1ms)) << how;
    runs.enter(8, t0 + 1ms);
    EXPECT_EQ(runs.current(), 8u);
    // The new run is live: the old one's observations (a late sample) are foreign.
    EXPECT_FALSE(runs.may_serve(7, t0 + 2ms)) << how;
  }
}

TEST(RunTrackerTest, ModesOfOtherRunsDoNotEndTheServedOne) {
  RunTracker runs(3s);
  runs.enter(7, t0);
  runs.finished(9);
  runs.set_mode(9, RunMode::kStopping);
  runs.set_mode(10, RunMode::kGone);
  EXPECT_FALSE(runs.may_serve(9, t0 + 1s));
  EXPECT_EQ(runs.mode(7), RunMode::kUnknown);
  EXPECT_EQ(runs.mode(9), RunMode::kStopping);
}

TEST(RunTrackerTest, TheServedRunsModeIsKeptAmongManyRuns) {
  RunTracker runs(3s);
  runs.enter(1, t0);
  runs.set_mode(1, RunMode::kPaused);
  for (uint64_t r = 2; r < 100; ++r) runs.set_mode(r, RunMode::kRunning);
  EXPECT_EQ(runs.mode(1), RunMode::kPaused);
  EXPECT_EQ(runs.mode(2), RunMode::kUnknown);
  EXPECT_EQ(runs.mode(99), RunMode::kRunning);
  EXPECT_FALSE(runs.may_serve(50, t0 + 1h));
}

TEST(RunTrackerTest, ModeNames) {
  EXPECT_STREQ(run_mode_name(RunMode::kPaused), "paused");
  EXPECT_STREQ(run_mode_name(RunMode::kGone), "gone");
  EXPECT_STREQ(run_mode_name(RunMode::kUnknown), "unknown");
}

}  // namespace
}  // namespace isac::uav
