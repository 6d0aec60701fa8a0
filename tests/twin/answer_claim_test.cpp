// The answer table's agent claims (AnswerTable::claim): the first agent to answer a UAV keeps
// it; a second agent answering the same step is dropped (whichever came first that step, the
// first agent's answer is the one kept); an agent answering while the first is silent stands in.
#include <gtest/gtest.h>

#include "services/twin/answers.hpp"

namespace isac::twin {
namespace {

// An agent id whose first byte is `tag`.
AgentId agent(uint8_t tag) {
  AgentId id{};
  id[0] = tag;
  return id;
}

// An action of UAV `uav` with move `move`, silent.
isac::msg::Action action(int uav, int move) {
  isac::msg::Action a;
  a.uav_id(uav);
  a.move(move);
  a.power_index(sim::kSilentPower);
  return a;
}

TEST(AnswerClaimTest, SecondAgentAnsweringTheSameStepIsDroppedForTheRun) {
  AnswerTable table(2, 4);
  const Claim first = table.claim(0, agent(1), AnswerKind::kAction);
  EXPECT_TRUE(first.accept);
  EXPECT_FALSE(first.dropped);
  const Claim second = table.claim(0, agent(2), AnswerKind::kAction);
  EXPECT_FALSE(second.accept);
  ASSERT_TRUE(second.dropped);
  EXPECT_EQ(*second.dropped, agent(2));
  EXPECT_EQ(second.first, agent(1));
  // Dropped for the run: refused in later steps, and not reported again.
  table.clear();
  const Claim later = table.claim(0, agent(2), AnswerKind::kAction);
  EXPECT_FALSE(later.accept);
  EXPECT_FALSE(later.dropped);
  // Another UAV is not concerned.
  EXPECT_TRUE(table.claim(1, agent(2), AnswerKind::kAction).accept);
}

TEST(AnswerClaimTest, FirstAgentsAnswerReplacesAStandInOfTheSameStep) {
  AnswerTable table(1, 4);
  EXPECT_TRUE(table.claim(0, agent(1), AnswerKind::kAction).accept);
  table.clear();
  // Agent 2 answers first in this step: it stands in for the silent agent 1 ...
  const Claim stand_in = table.claim(0, agent(2), AnswerKind::kAction);
  EXPECT_TRUE(stand_in.accept);
  EXPECT_EQ(table.record(action(0, 3)), Recorded::kCompletedAll);
  // ... until agent 1 answers the same step: agent 2 is dropped and agent 1's answer replaces its.
  const Claim back = table.claim(0, agent(1), AnswerKind::kAction);
  EXPECT_TRUE(back.accept);
  EXPECT_TRUE(back.replace);
  ASSERT_TRUE(back.dropped);
  EXPECT_EQ(*back.dropped, agent(2));
  EXPECT_EQ(table.record(action(0, 5), back.replace), Recorded::kAccepted);
  EXPECT_TRUE(table.all_complete());
  sim::BatchActions actions;
  actions.move.assign(1, 0);
  actions.power.assign(1, 0);
  actions.message.assign(4, 0.0f);
  std::vector<uint8_t> answered(1, 0);
  table.apply(actions, answered);
  EXPECT_EQ(actions.move[0], 5);
}

TEST(AnswerClaimTest, StandInOfBothKindsIsDroppedOnce) {
  AnswerTable table(1, 4);
  EXPECT_TRUE(table.claim(0, agent(1), AnswerKind::kAction).accept);
  table.clear();
  // Agent 2 stands in with an action and a message before agent 1 answers the step ...
  EXPECT_TRUE(table.claim(0, agent(2), AnswerKind::kAction).accept);
  EXPECT_TRUE(table.claim(0, agent(2), AnswerKind::kMessage).accept);
  // ... agent 1's action drops it, and agent 1's message replaces its message without
  // dropping (and reporting) it a second time.
  const Claim action_back = table.claim(0, agent(1), AnswerKind::kAction);
  EXPECT_TRUE(action_back.replace);
  ASSERT_TRUE(action_back.dropped);
  EXPECT_EQ(*action_back.dropped, agent(2));
  const Claim message_back = table.claim(0, agent(1), AnswerKind::kMessage);
  EXPECT_TRUE(message_back.accept);
  EXPECT_TRUE(message_back.replace);
  EXPECT_FALSE(message_back.dropped);
  // Agent 2's later answers are refused, silently.
  const Claim later = table.claim(0, agent(2), AnswerKind::kMessage);
  EXPECT_FALSE(later.accept);
  EXPECT_FALSE(later.dropped);
}

TEST(AnswerClaimTest, AgentAnsweringWhileTheFirstIsSilentStandsIn) {
  AnswerTable table(1, 4);
  EXPECT_TRUE(table.claim(0, agent(1), AnswerKind::kAction).accept);
  for (int step = 0; step < 3; ++step) {
    table.clear();
    const Claim c = table.claim(0, agent(2), AnswerKind::kAction);
    EXPECT_TRUE(c.accept) << step;
    EXPECT_FALSE(c.dropped) << step;
  }
  // Action and message writers are claimed on their own: the same agent's message is fine.
  EXPECT_TRUE(table.claim(0, agent(2), AnswerKind::kMessage).accept);
}

}  // namespace
}  // namespace isac::twin
