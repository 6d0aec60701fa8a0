// The report module on hand-worked data: bands over runs, the figure CSV and gnuplot script
// (reference lines included), evaluation rows over seeds, the scripted baselines' levels,
// and the comparison table's CSV, markdown and JSON columns.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"
#include "services/report/comparison.hpp"
#include "services/report/figure.hpp"
#include "services/sim/config.hpp"

namespace isac::report {
namespace {

TEST(Figure, BandIsMeanMinMaxOverRunsAsLongAsTheShortest) {
  const Band b = band_of({{1, 2, 3}, {3, 6}, {2, 4, 9}});
  EXPECT_EQ(b.mean, (std::vector<double>{2, 4}));
  EXPECT_EQ(b.min, (std::vector<double>{1, 2}));
  EXPECT_EQ(b.max, (std::vector<double>{3, 6}));
  EXPECT_TRUE(band_of({}).mean.empty());
}

TEST(Figure, CsvHasThreeColumnsPerCurveAndBlanksPastAShortCurve) {
  Figure f{"fig", "title", "y", {"a", "b"}, {band_of({{1, 2}}), band_of({{5}})}, {}, ""};
  EXPECT_EQ(figure_csv(f), "epoch,a_mean,a_min,a_max,b_mean,b_min,b_max\n1,1,1,1,5,5,5\n2,2,2,2,,,\n");
  // The script reads curve b's band from columns 6:7 and its mean from column 5.
  const std::string script = figure_gnuplot_script(f);
  EXPECT_NE(script.find("using 1:6:7 with filledcurves lc 2"), std::string::npos) << script;
  EXPECT_NE(script.find("using 1:5 with lines lw 2 lc 2 title 'b'"), std::string::npos) << script;
  EXPECT_NE(script.find("set output 'fig.png'"), std::string::npos) << script;
}

TEST(Figure, WriteFigureSummarisesTheFinalValues) {
  const std::string dir = ::testing::TempDir() + "/report_fig_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  Figure f{"fig", "title", "y", {"a"}, {band_of({{1, 4, 2}, {3, 6, 4}})}, {}, ""};
  const nlohmann::json j = write_figure(dir, f, false);
  EXPECT_EQ(j.at("csv"), "fig.csv");
  EXPECT_EQ(j.at("png"), "");
  EXPECT_EQ(j.at("curves").at("a").at("final_mean"), 3.0);
  EXPECT_EQ(j.at("curves").at("a").at("final_min"), 2.0);
  EXPECT_EQ(j.at("curves").at("a").at("final_max"), 4.0);
  EXPECT_EQ(j.at("curves").at("a").at("best_mean"), 5.0);
  std::ifstream in(dir + "/fig.csv");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), figure_csv(f));
  std::filesystem::remove_all(dir);
}

TEST(Figure, ReferenceLevelsAreConstantColumnsAndDashedLinesInTheCurvesColour) {
  Figure f{"fig", "title", "y", {"a", "b"}, {band_of({{1, 2}}), band_of({{5, 6}})}, {}, ""};
  f.references = {{"a_lawnmower", 97.5, 0, 4}, {"b_random", 80, 1, 2}};
  f.measure = "coverage";
  EXPECT_EQ(figure_csv(f),
            "epoch,a_mean,a_min,a_max,b_mean,b_min,b_max,a_lawnmower,b_random\n1,1,1,1,5,5,5,97.5,80\n"
            "2,2,2,2,6,6,6,97.5,80\n");
  // The references follow the 1 + 3 * 2 curve columns: 8 and 9.
  const std::string script = figure_gnuplot_script(f);
  EXPECT_NE(script.find("using 1:8 with lines lw 1.5 dt 4 lc 1 title 'a lawnmower'"), std::string::npos) << script;
  EXPECT_NE(script.find("using 1:9 with lines lw 1.5 dt 2 lc 2 title 'b random'"), std::string::npos) << script;
  const std::string dir = ::testing::TempDir() + "/report_fig_refs_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const nlohmann::json j = write_figure(dir, f, false);
  EXPECT_EQ(j.at("references").at("a_lawnmower"), 97.5);
  EXPECT_EQ(j.at("references").at("b_random"), 80.0);
  EXPECT_EQ(j.at("measure"), "coverage");
  std::filesystem::remove_all(dir);
}

TEST(Comparison, ScriptedLevelsAreTheMeanOverSeedsOfEachSeedsEpisodeMean) {
  nlohmann::json d;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> d;
  d["episode"]["max_steps"] = 10;
  const sim::Model model = sim::make_model(sim::parse_config(d));
  const std::vector<ScriptedLevel> levels = scripted_levels(model, 100001, 2, 3);
  ASSERT_EQ(levels.size(), scripted::scripted_baseline_names().size());
  for (size_t k = 0; k < levels.size(); ++k) {
    const std::string& name = scripted::scripted_baseline_names()[k];
    EXPECT_EQ(levels[k].policy, name);
    double coverage = 0, instant = 0;
    for (uint64_t seed : {100001u, 100002u}) {
      const auto episodes = scripted::run_scripted_episodes(model, name, 3, seed);
      ASSERT_EQ(episodes.size(), 3u);
      for (const auto& e : episodes) {
        coverage += e.coverage / 6;
        instant += e.instant_coverage_mean / 6;
      }
    }
    EXPECT_NEAR(levels[k].coverage, coverage, 1e-12) << name;
    EXPECT_NEAR(levels[k].instant_coverage, instant, 1e-12) << name;
    // Ten steps of five UAVs sense some targets but (instantaneously) never all.
    EXPECT_GT(levels[k].instant_coverage, 0.0) << name;
    EXPECT_LT(levels[k].instant_coverage, levels[k].coverage) << name;
  }
}

TEST(Comparison, RowIsTheMeanAndStdOverSeedsOfEachSeedsMean) {
  // Seed 10: coverages 0.2 and 0.4 (mean 0.3); seed 11: 0.5 (mean 0.5).
  std::vector<uint64_t> seeds;
  const ComparisonRow row = evaluate_row("p", 10, 2, [&](uint64_t seed) {
    seeds.push_back(seed);
    std::vector<sim::EpisodeResult> out(seed == 10 ? 2 : 1);
    for (size_t i = 0; i < out.size(); ++i) {
      out[i].coverage = seed == 10 ? 0.2 + 0.2 * static_cast<double>(i) : 0.5;
      out[i].efficiency = 0.25;
      out[i].instant_coverage_mean = seed == 10 ? 0.1 : 0.2;
      out[i].discounted_reward = static_cast<double>(seed);
    }
    return out;
  });
  EXPECT_EQ(seeds, (std::vector<uint64_t>{10, 11}));
  EXPECT_EQ(row.policy, "p");
  EXPECT_DOUBLE_EQ(row.coverage.mean, 0.4);
  EXPECT_DOUBLE_EQ(row.efficiency.mean, 0.25);
  EXPECT_DOUBLE_EQ(row.instant_coverage.mean, 0.15);
  EXPECT_DOUBLE_EQ(row.instant_coverage.std, 0.05);
  EXPECT_DOUBLE_EQ(row.efficiency.std, 0.0);
  EXPECT_DOUBLE_EQ(row.discounted_reward.mean, 10.5);
  EXPECT_GT(row.coverage.std, 0.0);
}

TEST(Comparison, CsvMarkdownAndJsonHaveTheMetricColumns) {
  const std::vector<ComparisonRow> rows{{"greedy", {0.5, 0.25}, {0.125, 0}, {100, 2}, {0.25, 0.0625}}};
  EXPECT_EQ(
      comparison_csv(rows),
      "policy,coverage_mean,coverage_std,instant_coverage_mean,instant_coverage_std,efficiency_mean,"
      "efficiency_std,discounted_reward_mean,discounted_reward_std\n\"greedy\",0.5,0.25,0.25,0.0625,0.125,0,100,2\n");
  EXPECT_EQ(comparison_markdown(rows, "M = 5, q = 100"),
            "| policy (M = 5, q = 100) | coverage % | instant coverage % | efficiency % | discounted reward |\n"
            "|---|---|---|---|---|\n| greedy | 50.0 ± 25.0 | 25.0 ± 6.2 | 12.5 ± 0.0 | 100.0 ± 2.0 |\n");
  const nlohmann::json j = comparison_json(rows);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0].at("policy"), "greedy");
  EXPECT_EQ(j[0].size(), 1 + 2 * comparison_metrics().size());
  EXPECT_EQ(j[0].at("discounted_reward_std"), 2.0);
}

TEST(Comparison, ScriptedRowsAreTheThreeBaselines) {
  nlohmann::json d;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> d;
  d["episode"]["max_steps"] = 5;
  const sim::Model model = sim::make_model(sim::parse_config(d));
  const std::vector<ComparisonRow> rows = scripted_rows(model, 100001, 2, 1);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].policy, "random");
  EXPECT_EQ(rows[1].policy, "greedy");
  EXPECT_EQ(rows[2].policy, "lawnmower");
  for (const auto& r : rows) {
    EXPECT_GT(r.coverage.mean, 0.0) << r.policy;
    EXPECT_LE(r.coverage.mean, 1.0) << r.policy;
  }
}

}  // namespace
}  // namespace isac::report
