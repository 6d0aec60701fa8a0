// DecisionBatch (agents/uav/decision_batch.hpp): a step's observations of the served UAVs are
// collected once each (a re-sent copy is refused), overtaken by a later step or another run,
// behind for an earlier step of the same run, and handed over in increasing UAV order.
#include "agents/uav/decision_batch.hpp"

#include <vector>

#include <gtest/gtest.h>

namespace isac::uav {
namespace {

void fill(DecisionBatch::Slot* slot, float value) {
  ASSERT_NE(slot, nullptr);
  slot->observation.assign(2, value);
  slot->adapted.assign(3, -value);
}

TEST(DecisionBatchTest, CollectsEachUavOnceAndHandsThemOverInOrder) {
  DecisionBatch batch;
  const dds::WireStep at{9, 1, 4};
  fill(batch.enter(5, at, false), 5);
  fill(batch.enter(2, at, false), 2);
  EXPECT_EQ(batch.enter(5, at, false), nullptr);
  EXPECT_EQ(batch.size(), 2u);
  EXPECT_FALSE(batch.batched());
  std::vector<int> ids;
  std::vector<float> obs, adapted;
  batch.take(ids, obs, adapted);
  EXPECT_EQ(ids, (std::vector<int>{2, 5}));
  EXPECT_EQ(obs, (std::vector<float>{2, 2, 5, 5}));
  EXPECT_EQ(adapted, (std::vector<float>{-2, -2, -2, -5, -5, -5}));
  EXPECT_EQ(batch.size(), 0u);
  // The slots are reused: the next step starts empty.
  fill(batch.enter(5, {9, 1, 5}, true), 7);
  EXPECT_TRUE(batch.batched());
  batch.take(ids, obs, adapted);
  EXPECT_EQ(ids, (std::vector<int>{5}));
}

TEST(DecisionBatchTest, LaterStepsOvertakeAndEarlierOnesAreBehind) {
  DecisionBatch batch;
  EXPECT_FALSE(batch.overtaken_by({9, 0, 0}));
  EXPECT_FALSE(batch.behind({9, 0, 0}));
  fill(batch.enter(0, {9, 2, 10}, false), 1);
  EXPECT_TRUE(batch.overtaken_by({9, 2, 11}));
  EXPECT_TRUE(batch.overtaken_by({9, 3, 0}));
  EXPECT_TRUE(batch.overtaken_by({8, 0, 0}));
  EXPECT_FALSE(batch.overtaken_by({9, 2, 10}));
  EXPECT_TRUE(batch.behind({9, 2, 9}));
  EXPECT_TRUE(batch.behind({9, 1, 50}));
  EXPECT_FALSE(batch.behind({8, 1, 50}));
}

TEST(DecisionBatchTest, ARemovedUavLeavesTheBatch) {
  DecisionBatch batch;
  fill(batch.enter(1, {1, 0, 0}, false), 1);
  fill(batch.enter(3, {1, 0, 0}, false), 3);
  batch.remove(1);
  batch.remove(1);
  batch.remove(42);
  EXPECT_EQ(batch.size(), 1u);
  std::vector<int> ids;
  std::vector<float> obs, adapted;
  batch.take(ids, obs, adapted);
  EXPECT_EQ(ids, (std::vector<int>{3}));
}

}  // namespace
}  // namespace isac::uav
