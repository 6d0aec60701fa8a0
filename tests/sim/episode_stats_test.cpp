#include "services/sim/episode_stats.hpp"

#include <cmath>
#include <vector>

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

TEST(EpisodeStats, InstantCoverageHasSpreadAndStandardErrorsBesideCoverage) {
  std::vector<EpisodeResult> runs(4);
  const double coverage[] = {0.9, 0.8, 1.0, 0.7}, instant[] = {0.2, 0.3, 0.25, 0.45};
  for (int e = 0; e < 4; ++e) {
    runs[e].coverage = coverage[e];
    runs[e].instant_coverage_mean = instant[e];
  }
  const auto j = summarize_episodes("lawnmower", runs);
  // instant: mean 0.3, population std sqrt(0.035 / 4); standard error = sample std / sqrt(4).
  EXPECT_DOUBLE_EQ(j["instant_coverage_mean"].get<double>(), 0.3);
  EXPECT_NEAR(j["instant_coverage_std"].get<double>(), std::sqrt(0.035 / 4), 1e-12);
  EXPECT_NEAR(j["instant_coverage_stderr"].get<double>(), std::sqrt(0.035 / 3) / 2, 1e-12);
  // coverage: mean 0.85, squared deviations sum 0.05.
  EXPECT_NEAR(j["coverage_stderr"].get<double>(), std::sqrt(0.05 / 3) / 2, 1e-12);
  EXPECT_EQ(j["per_episode"][3]["instant_coverage_mean"].get<double>(), 0.45);
  // One episode has no standard error.
  EXPECT_EQ(summarize_episodes("random", {runs[0]})["coverage_stderr"].get<double>(), 0.0);
}

}  // namespace
}  // namespace isac::sim
