// The EpochStats field table drives the CSV header, the CSV row and the JSON line alike,
// and both read back; an epoch sums or averages its updates as the table says.
#include "services/train/epoch_stats.hpp"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace isac::train {
namespace {

// Stats whose values survive the CSV's rounding (%.6f, %.6g, %.4f, %.1f).
EpochStats sample_stats() {
  EpochStats s;
  s.epoch = 7;
  s.episodes = 48;
  s.updates = 3;
  s.coverage = 0.8125;
  s.instant_coverage = 0.25;
  s.discounted_reward = 1234.5;
  s.efficiency = 0.5;
  s.policy_loss = -0.125;
  s.value_loss = 2.5;
  s.entropy = 3.75;
  s.total_loss = 0.0625;
  s.grad_norm = 1.5;
  s.env_steps = 4800;
  s.seconds = 2.25;
  s.rollout_seconds = 1.5;
  s.update_seconds = 0.75;
  s.env_steps_per_s = 2133.5;
  return s;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (const char c : line + ",") {
    if (c == ',') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  return cells;
}

TEST(EpochStats, HeaderRowAndJsonFollowTheTable) {
  const auto& fields = epoch_stats_fields();
  const std::vector<std::string> header = split(epoch_stats_csv_header());
  ASSERT_EQ(header.size(), fields.size());
  for (size_t i = 0; i < fields.size(); ++i) EXPECT_EQ(header[i], fields[i].name);
  EXPECT_EQ(split(epoch_stats_csv_row(sample_stats())).size(), fields.size());
  const nlohmann::json j = epoch_stats_json(sample_stats());
  EXPECT_EQ(j.size(), fields.size());
  for (const auto& f : fields) EXPECT_TRUE(j.contains(f.name)) << f.name;
  // The column set of the logs (docs/learning.md "Checkpoints, resume and logs").
  EXPECT_EQ(
      epoch_stats_csv_header(),
      "epoch,episodes,updates,coverage,instant_coverage,discounted_reward,efficiency,policy_loss,value_loss,"
      "entropy,total_loss,grad_norm,env_steps,seconds,rollout_seconds,update_seconds,env_steps_per_s,allreduce_ms,"
      "allreduce_wait_ms,imitation_loss,teacher_agreement");
  EXPECT_EQ(epoch_stats_csv_row(sample_stats()),
            "7,48,3,0.812500,0.250000,1234.500000,0.500000,-0.125,2.5,3.75,0.0625,1.5,4800,2.2500,1.5000,0.7500,"
            "2133.5,0.000,0.000,0,0.000000");
}

TEST(EpochStats, RowAndJsonReadBack) {
  const EpochStats s = sample_stats();
  const EpochStats from_csv = epoch_stats_from_csv_row(epoch_stats_csv_row(s));
  EXPECT_EQ(epoch_stats_json(from_csv), epoch_stats_json(s));
  const EpochStats from_json = epoch_stats_from_json(nlohmann::json::parse(epoch_stats_json(s).dump()));
  EXPECT_EQ(epoch_stats_json(from_json), epoch_stats_json(s));
  EXPECT_THROW(epoch_stats_from_csv_row("1,2,3"), std::invalid_argument);
}

TEST(EpochStats, AnEpochSumsCountsAndAveragesMeans) {
  EpochStats a = sample_stats(), b = sample_stats();
  b.coverage = 0.4375;
  b.episodes = 16;
  EpochStats epoch;
  add_update_stats(a, 2, epoch);
  add_update_stats(b, 2, epoch);
  EXPECT_EQ(epoch.episodes, 64);
  EXPECT_EQ(epoch.updates, 6);
  EXPECT_EQ(epoch.env_steps, 9600);
  EXPECT_DOUBLE_EQ(epoch.coverage, 0.625);
  EXPECT_DOUBLE_EQ(epoch.rollout_seconds, 3.0);
  // Set by the epoch itself.
  EXPECT_EQ(epoch.epoch, 0);
  EXPECT_EQ(epoch.seconds, 0.0);
  EXPECT_EQ(epoch.env_steps_per_s, 0.0);
}

TEST(EpochStats, DocsListTheColumnsOfTheTable) {
  std::ifstream in(std::string(ISAC_DOCS_DIR) + "/learning.md");
  ASSERT_TRUE(in);
  std::stringstream docs;
  docs << in.rdbuf();
  // The backticked list after "a test compares this list with it): ", line breaks as spaces.
  const std::string text = docs.str(), marker = "a test compares this list with it): `";
  const size_t begin = text.find(marker);
  ASSERT_NE(begin, std::string::npos) << "docs/learning.md lost the log column list";
  const size_t end = text.find('`', begin + marker.size());
  std::string listed;
  for (const char c : text.substr(begin + marker.size(), end - begin - marker.size())) {
    if (c != ' ' && c != '\n') listed += c;
  }
  EXPECT_EQ(listed, epoch_stats_csv_header());
}

}  // namespace
}  // namespace isac::train
