// Reward shaping on hand-worked small examples: team and agent credit (own links, shared new
// targets), the communication bonus, the novelty grid, and the shaper routing the comm bonus
// apart for comm_bonus_power_only.
#include "services/train/reward_shaping.hpp"

#include <vector>

#include <gtest/gtest.h>

#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

using sim::LinkStatus;

TEST(RewardShaping, TeamCreditGivesEveryUavTheTeamReward) {
  std::vector<float> row(3, -1.0f);
  credit_team(2.5, 3, row.data());
  EXPECT_EQ(row, (std::vector<float>{2.5f, 2.5f, 2.5f}));
}

TEST(RewardShaping, AgentCreditOfOwnLinks) {
  // q_max 2; UAV 0 sensed two links (12 and 15 dB), UAV 1 none; threshold 10 dB.
  const std::vector<double> snr_db{12, 15, 99, 99};
  const std::vector<int> count{2, 0};
  std::vector<float> row(2, -1.0f);
  credit_own_links(sim::RewardMode::kDbAboveThreshold, 2, 2, snr_db.data(), count.data(), 10, row.data());
  EXPECT_EQ(row, (std::vector<float>{7.0f, 0.0f}));
  credit_own_links(sim::RewardMode::kSensedCount, 2, 2, snr_db.data(), count.data(), 10, row.data());
  EXPECT_EQ(row, (std::vector<float>{2.0f, 0.0f}));
}

TEST(RewardShaping, ANewTargetIsSharedByTheUavsThatSensedIt) {
  // 4 targets, 2 base stations (link = bs * 4 + target), q_max 2; target 0 was covered.
  // UAV 0: target 0 (old) and target 1 via bs 1; UAV 1: target 1 and target 2 via bs 1;
  // UAV 2: target 2. Targets 1 and 2 are new, each sensed by two UAVs: 1/2 each.
  const std::vector<uint8_t> covered_before{1, 0, 0, 0};
  const std::vector<int> links{0, 5, 1, 6, 2, -1};
  const std::vector<int> count{2, 2, 1};
  std::vector<int> sensed_by;
  std::vector<float> row(3, -1.0f);
  credit_new_targets(3, 4, 2, covered_before.data(), links.data(), count.data(), sensed_by, row.data());
  EXPECT_EQ(row, (std::vector<float>{0.5f, 1.0f, 0.5f}));
  EXPECT_EQ(sensed_by, (std::vector<int>{0, 2, 2, 0}));
  // Nothing new: nothing credited.
  const std::vector<uint8_t> all_covered{1, 1, 1, 1};
  credit_new_targets(3, 4, 2, all_covered.data(), links.data(), count.data(), sensed_by, row.data());
  EXPECT_EQ(row, (std::vector<float>{0, 0, 0}));
}

TEST(RewardShaping, CommBonusIsTheShareOfDecodedMessages) {
  // link_status[tx][rx]: UAV 0's message decoded by 1 only, UAV 1's by both, UAV 2's by none.
  const LinkStatus D = LinkStatus::kDecoded, L = LinkStatus::kLost, X = LinkStatus::kDetected;
  const std::vector<LinkStatus> status{L, D, L, D, L, D, X, L, L};
  std::vector<float> own{1, 1, 1};
  add_comm_bonus(3, status.data(), 0.5, false, own.data());
  EXPECT_EQ(own, (std::vector<float>{1.25f, 1.5f, 1.0f}));
  std::vector<float> team{1, 1, 1};
  add_comm_bonus(3, status.data(), 0.5, true, team.data());
  EXPECT_EQ(team, (std::vector<float>{1.75f, 1.75f, 1.75f}));
}

TEST(RewardShaping, NoveltyGridRewardsTheFirstVisitOfACell) {
  // 250 m x 150 m in 100 m cells: 3 x 2 cells, the last ones clipped.
  NoveltyGrid grid(250, 150, 100, 2);
  EXPECT_EQ(grid.cells_x(), 3);
  EXPECT_EQ(grid.cells_y(), 2);
  const double far[3] = {260, 170, 0}, outside[3] = {-5, -5, 0};
  EXPECT_EQ(grid.cell_of(far), 5u);
  EXPECT_EQ(grid.cell_of(outside), 0u);
  // Env 0 starts with its UAVs in cells 0 and 1.
  grid.reset_env(0, 2, std::vector<double>{10, 10, 0, 150, 10, 0}.data());
  grid.reset_env(1, 2, std::vector<double>{10, 10, 0, 10, 10, 0}.data());
  // UAV 0 stays in cell 0, UAV 1 enters cell 2: only UAV 1 earns the bonus.
  std::vector<float> row{0, 0};
  grid.add_bonus(0, 2, std::vector<double>{20, 10, 0, 220, 10, 0}.data(), 0.5, false, row.data());
  EXPECT_EQ(row, (std::vector<float>{0.0f, 0.5f}));
  // Both enter cell 3 in the same step: the first counts it, the second finds it visited.
  row = {0, 0};
  grid.add_bonus(0, 2, std::vector<double>{10, 110, 0, 20, 120, 0}.data(), 0.5, false, row.data());
  EXPECT_EQ(row, (std::vector<float>{0.5f, 0.0f}));
  // Team credit: the sum to each; env 1 has its own cells (cell 2 is new there).
  row = {1, 1};
  grid.add_bonus(1, 2, std::vector<double>{220, 10, 0, 150, 10, 0}.data(), 0.5, true, row.data());
  EXPECT_EQ(row, (std::vector<float>{2.0f, 2.0f}));
  // A new episode forgets the visits.
  grid.reset_env(0, 2, std::vector<double>{10, 10, 0, 10, 10, 0}.data());
  row = {0, 0};
  grid.add_bonus(0, 2, std::vector<double>{220, 10, 0, 10, 10, 0}.data(), 0.5, false, row.data());
  EXPECT_EQ(row, (std::vector<float>{0.5f, 0.0f}));
}

TEST(RewardShaping, ShaperKeepsThePowerOnlyCommBonusApart) {
  // Team credit, 3 UAVs: every message decoded gives each UAV a bonus of 0.2, summed 0.6.
  nlohmann::json d = policy::testing::toy_document();
  d["train"]["comm_bonus"] = 0.2;
  const sim::Config config = sim::parse_config(d);
  const sim::Model model = sim::make_model(config);
  const TrainConfig train = parse_train_config(config);
  sim::BatchState state = sim::make_batch_state(model, 2);
  state.metrics[1].reward = 4.0;
  std::fill(state.link_status.begin(), state.link_status.end(), LinkStatus::kDecoded);
  RewardShaper shaper(config, model, train, 2);
  EXPECT_FALSE(shaper.needs_covered_before());
  std::vector<int> scratch;
  std::vector<float> row(3), comm_row(3, -1.0f);
  shaper.shape(1, state, nullptr, 0.2, scratch, row.data(), nullptr);
  for (const float r : row) EXPECT_FLOAT_EQ(r, 4.6f);
  shaper.shape(1, state, nullptr, 0.2, scratch, row.data(), comm_row.data());
  EXPECT_EQ(row, (std::vector<float>{4, 4, 4}));
  for (const float r : comm_row) EXPECT_FLOAT_EQ(r, 0.6f);
  // No bonus this epoch: the comm row is left alone.
  comm_row.assign(3, -1.0f);
  shaper.shape(1, state, nullptr, 0.0, scratch, row.data(), comm_row.data());
  EXPECT_EQ(comm_row, (std::vector<float>{-1, -1, -1}));
}

}  // namespace
}  // namespace isac::train
