#include "services/sim/episode_stats.hpp"

#include <gtest/gtest.h>

namespace isac::sim {
namespace {

TEST(EpisodeStats, DiscountedRewardAndEfficiency) {
  EpisodeAccumulator acc(0.5);
  StepMetrics m;
  m.reward = 4;
  m.transmitted = 10;
  m.decoded = 9;
  m.episode_coverage = 0.2;
  m.instant_coverage = 0.1;
  acc.add(m);
  m.reward = 8;
  m.decoded = 7;
  m.episode_coverage = 0.5;
  m.instant_coverage = 0.3;
  acc.add(m);
  const EpisodeResult r = acc.result();
  EXPECT_DOUBLE_EQ(r.discounted_reward, 4 + 0.5 * 8);
  EXPECT_DOUBLE_EQ(r.total_reward, 12);
  EXPECT_DOUBLE_EQ(r.efficiency, 16.0 / 20.0);
  EXPECT_DOUBLE_EQ(r.coverage, 0.5);
  EXPECT_DOUBLE_EQ(r.instant_coverage_mean, 0.2);
  EXPECT_EQ(r.steps, 2);
}

TEST(EpisodeStats, SummaryKeys) {
  EpisodeResult a, b;
  a.coverage = 0.4;
  b.coverage = 0.6;
  a.efficiency = 1;
  b.efficiency = 0.5;
  const auto j = summarize_episodes("lawnmower", {a, b});
  EXPECT_EQ(j["policy"], "lawnmower");
  EXPECT_EQ(j["episodes"], 2);
  EXPECT_DOUBLE_EQ(j["coverage_mean"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["coverage_std"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(j["efficiency_mean"].get<double>(), 0.75);
  EXPECT_TRUE(j.contains("discounted_reward_mean"));
  EXPECT_EQ(j["per_episode"].size(), 2u);
}

}  // namespace
}  // namespace isac::sim
