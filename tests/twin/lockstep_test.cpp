// Lockstep (services/twin/lockstep.hpp): the rules of the twin's lockstep without DDS or
// processes, with the time given by the test. A step closes when every answer is in or at its
// deadline (the join timeout for a run's first step; real time caps it by the tick), never
// before; UAVs without an action hover and are counted missed; answers for another step are
// stale, malformed ones rejected; a second agent answering a served UAV is dropped; pause,
// step, resume, stop and reset gate the loop; a reset while a new run is queued ends the run.
#include "services/twin/lockstep.hpp"

#include <chrono>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/config.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using Clock = LockstepClock;

const Clock::time_point t0 = Clock::time_point{} + 1h;
constexpr uint64_t kRun = 77;

sim::Model small_model() {
  nlohmann::json doc = sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json").source;
  doc["uav"]["count"] = 3;
  return sim::make_model(sim::parse_config(doc));
}

AgentId agent(uint8_t id) {
  AgentId a{};
  a[0] = id;
  return a;
}

isac::msg::Action action(int uav, uint32_t episode, uint32_t step, int move = 0, int power = sim::kSilentPower,
                         uint64_t run = kRun) {
  isac::msg::Action a;
  a.run_id(run);
  a.episode(episode);
  a.step(step);
  a.uav_id(uav);
  a.move(move);
  a.power_index(power);
  return a;
}

struct LockstepTest : ::testing::Test {
  sim::Model model = small_model();
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  std::vector<uint8_t> answered = std::vector<uint8_t>(model.num_uavs, 0);

  LockstepRules rules(int deadline_ms = 200, int join_ms = 0) {
    LockstepRules r;
    r.deadline_ms = deadline_ms;
    r.join_timeout_ms = join_ms;
    return r;
  }
};

TEST_F(LockstepTest, AStepClosesAtItsDeadlineWithTheSilentUavsMissed) {
  Lockstep l(model, kRun, rules(200));
  ASSERT_EQ(l.gate(), Gate::kOpen);
  l.open(0, 0);
  const Clock::time_point deadline = l.start_clock(t0, /*first_of_run=*/false);
  EXPECT_EQ(deadline, t0 + 200ms);
  EXPECT_FALSE(l.take(action(0, 0, 0, 3), agent(1), t0 + 1ms).duplicate);
  EXPECT_FALSE(l.due(t0 + 199ms));
  EXPECT_EQ(l.silent(), (std::vector<int>{1, 2}));
  EXPECT_TRUE(l.due(t0 + 200ms));
  const auto closed = l.close(actions, answered);
  ASSERT_TRUE(closed.has_value());
  EXPECT_EQ(closed->gaps.missed_actions, 2);
  EXPECT_EQ(closed->latency_ms, -1);
  EXPECT_EQ(actions.move[0], 3);
  EXPECT_EQ(actions.move[1], sim::kHoverMove);
  EXPECT_EQ(answered, (std::vector<uint8_t>{1, 0, 0}));
  EXPECT_EQ(l.counters().missed_actions(), 2u);
  EXPECT_EQ(l.counters().steps(), 1u);
  EXPECT_EQ(l.step_latency_ms().count(), 0u);
}

TEST_F(LockstepTest, EveryAnswerInClosesTheStepWithItsLatency) {
  Lockstep l(model, kRun, rules(200));
  l.open(0, 4);
  l.start_clock(t0, false);
  for (int m = 0; m < 3; ++m) {
    const Taken t = l.take(action(m, 0, 4), agent(1), t0 + std::chrono::milliseconds(m + 1));
    EXPECT_EQ(t.completed_all, m == 2) << m;
  }
  EXPECT_TRUE(l.due(t0 + 3ms));
  const auto closed = l.close(actions, answered);
  ASSERT_TRUE(closed.has_value());
  EXPECT_EQ(closed->gaps.missed_actions, 0);
  EXPECT_DOUBLE_EQ(closed->latency_ms, 3.0);
  EXPECT_EQ(l.step_latency_ms().count(), 1u);
}

TEST_F(LockstepTest, TheRunsFirstStepWaitsTheJoinTimeoutAndRealTimeCapsTheRest) {
  LockstepRules r = rules(500, 10000);
  r.realtime = true;
  r.step_s = 0.1;
  Lockstep l(model, kRun, r);
  l.open(0, 0);
  EXPECT_EQ(l.start_clock(t0, /*first_of_run=*/true), t0 + 10s);
  l.close(actions, answered);
  l.open(0, 1);
  // The next tick is one step_s after the previous one: it caps the 500 ms deadline.
  EXPECT_EQ(l.start_clock(t0 + 50ms, false), t0 + 200ms);
  EXPECT_EQ(l.next_tick(), t0 + 200ms);
}

TEST_F(LockstepTest, AnswersForAnotherStepAreStaleAndMalformedOnesRejected) {
  Lockstep l(model, kRun, rules());
  l.open(2, 7);
  l.start_clock(t0, false);
  EXPECT_EQ(l.take(action(0, 2, 6), agent(1), t0).check.verdict, Verdict::kStale);
  EXPECT_EQ(l.take(action(0, 2, 7, 0, sim::kSilentPower, kRun + 1), agent(1), t0).check.verdict, Verdict::kStale);
  EXPECT_EQ(l.take(action(0, 2, 7, 99), agent(1), t0).check.verdict, Verdict::kRejected);
  EXPECT_EQ(l.take(action(7, 2, 7), agent(1), t0).check.verdict, Verdict::kRejected);
  // A second action of the same step is a duplicate (stale).
  EXPECT_FALSE(l.take(action(0, 2, 7), agent(1), t0).duplicate);
  EXPECT_TRUE(l.take(action(0, 2, 7), agent(1), t0).duplicate);
  const auto& c = l.counters();
  EXPECT_EQ(c.received_actions(), 6u);
  EXPECT_EQ(c.stale_actions(), 3u);
  EXPECT_EQ(c.rejected_actions(), 2u);
  EXPECT_EQ(c.accepted_actions(), 1u);
  // After the step closed, even its own answers are stale.
  l.close(actions, answered);
  EXPECT_EQ(l.take(action(1, 2, 7), agent(1), t0).check.verdict, Verdict::kStale);
}

TEST_F(LockstepTest, ASecondAgentAnsweringAServedUavIsDropped) {
  Lockstep l(model, kRun, rules());
  l.open(0, 0);
  l.start_clock(t0, false);
  EXPECT_FALSE(l.take(action(1, 0, 0), agent(1), t0).dropped.has_value());
  const Taken second = l.take(action(1, 0, 0), agent(2), t0);
  ASSERT_TRUE(second.dropped.has_value());
  EXPECT_EQ(*second.dropped, agent(2));
  EXPECT_EQ(second.first, agent(1));
  EXPECT_EQ(l.counters().second_writers(), 1u);
  // The dropped agent's later answers are not taken.
  l.close(actions, answered);
  l.open(0, 1);
  l.start_clock(t0 + 1s, false);
  EXPECT_TRUE(l.take(action(1, 0, 1), agent(2), t0 + 1s).duplicate);
  EXPECT_FALSE(l.take(action(1, 0, 1), agent(1), t0 + 1s).duplicate);
}

TEST_F(LockstepTest, PauseStepResumeAndStepWhileRunning) {
  Lockstep l(model, kRun, rules());
  EXPECT_EQ(l.command({TwinCommand::Kind::kStep, 1, {}}), "step needs a paused twin (mode is running): pause first");
  EXPECT_EQ(l.gate(), Gate::kOpen);
  EXPECT_EQ(l.command({TwinCommand::Kind::kPause, 1, {}}), "");
  EXPECT_EQ(l.gate(), Gate::kWait);
  EXPECT_EQ(l.command({TwinCommand::Kind::kStep, 2, {}}), "");
  for (uint32_t s = 0; s < 2; ++s) {
    ASSERT_EQ(l.gate(), Gate::kOpen) << s;
    l.open(0, s);
    l.start_clock(t0, false);
    l.close(actions, answered);
  }
  EXPECT_EQ(l.gate(), Gate::kWait);
  EXPECT_TRUE(l.paused());
  EXPECT_EQ(l.command({TwinCommand::Kind::kResume, 1, {}}), "");
  EXPECT_EQ(l.gate(), Gate::kOpen);
}

TEST_F(LockstepTest, AStartPausedRunWaitsForAStart) {
  LockstepRules r = rules();
  r.start_paused = true;
  Lockstep l(model, kRun, r);
  EXPECT_EQ(l.gate(), Gate::kWait);
  l.command({TwinCommand::Kind::kStart, 1, {}});
  EXPECT_EQ(l.gate(), Gate::kOpen);
}

TEST_F(LockstepTest, StopWinsOverResetAndAStoppedStepWithoutEveryAnswerIsNotTaken) {
  Lockstep l(model, kRun, rules());
  l.open(0, 0);
  l.start_clock(t0, false);
  l.take(action(0, 0, 0), agent(1), t0);
  l.command({TwinCommand::Kind::kReset, 1, 5});
  l.command({TwinCommand::Kind::kStop, 1, {}});
  EXPECT_TRUE(l.due(t0));
  EXPECT_FALSE(l.close(actions, answered).has_value());
  EXPECT_EQ(l.counters().steps(), 0u);
  EXPECT_EQ(l.gate(), Gate::kStopped);
}

TEST_F(LockstepTest, AResetPlaysTheNextEpisodeWithItsSeed) {
  LockstepRules r = rules();
  r.seed = 3;
  Lockstep l(model, kRun, r);
  l.command({TwinCommand::Kind::kReset, 1, 11});
  EXPECT_EQ(l.gate(), Gate::kReset);
  EXPECT_EQ(l.finish_reset(), 11u);
  EXPECT_EQ(l.run_seed(), 11u);
  EXPECT_EQ(l.gate(), Gate::kOpen);
  // Without a seed the run's seed stays.
  l.command({TwinCommand::Kind::kReset, 1, {}});
  EXPECT_EQ(l.finish_reset(), 11u);
}

TEST_F(LockstepTest, AResetWhileANewRunIsQueuedEndsTheRunAtOnce) {
  Lockstep l(model, kRun, rules());
  l.end_after_episode();
  EXPECT_EQ(l.gate(), Gate::kOpen);
  EXPECT_EQ(l.command({TwinCommand::Kind::kReset, 1, 9}), "");
  EXPECT_EQ(l.gate(), Gate::kStopped);
  EXPECT_FALSE(l.reset_requested());
}

}  // namespace
}  // namespace isac::twin
