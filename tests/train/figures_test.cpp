// isac figures at toy size: every file it promises, with the documented columns and keys.
#include "services/train/figures.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "services/sim/json_reader.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;

std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

int lines(const fs::path& p) {
  std::ifstream in(p);
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

TEST(Figures, WritesTheFiguresTheTableAndTheSummary) {
  FiguresOptions o;
  o.config_path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  o.out_dir = ::testing::TempDir() + "/figures_" + std::to_string(::getpid());
  o.epochs = 2;
  o.seeds = 2;
  o.episodes_per_epoch = 5;
  o.q_values = {25, 100};
  o.m_values = {3, 5};
  o.eval_seeds = 2;
  o.eval_episodes = 1;
  int progress_lines = 0;
  o.progress = [&](const std::string&) { ++progress_lines; };
  const auto summary = run_figures(o);
  const fs::path dir(o.out_dir);
  // Runs: (5, 25), (5, 100), (3, 100), two seeds each, two epochs each.
  EXPECT_EQ(progress_lines, 3 * 2 * 2);
  EXPECT_EQ(first_line(dir / "fig1_coverage.csv"), "epoch,q25_mean,q25_min,q25_max,q100_mean,q100_min,q100_max");
  EXPECT_EQ(lines(dir / "fig1_coverage.csv"), 1 + 2);
  EXPECT_EQ(first_line(dir / "fig2_reward.csv"), "epoch,M3_mean,M3_min,M3_max,M5_mean,M5_min,M5_max");
  EXPECT_TRUE(fs::exists(dir / "fig3_efficiency.csv"));
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    for (const char* png : {"fig1_coverage.png", "fig2_reward.png", "fig3_efficiency.png"}) {
      EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
    }
  }
  EXPECT_TRUE(fs::exists(dir / "runs/M5_q100_s2/checkpoint.pt"));
  EXPECT_EQ(lines(dir / "comparison.csv"), 1 + 7);
  ASSERT_TRUE(summary.contains("comparison"));
  std::set<std::string> names;
  for (const auto& row : summary["comparison"]) {
    names.insert(row["policy"].get<std::string>());
    EXPECT_GE(row["coverage_mean"].get<double>(), 0);
    EXPECT_LE(row["coverage_mean"].get<double>(), 1);
    EXPECT_GE(row["efficiency_mean"].get<double>(), 0);
    EXPECT_LE(row["efficiency_mean"].get<double>(), 1);
  }
  for (const char* n : {"random", "greedy", "lawnmower", "MARL, no communication", "MARL, perfect communication",
                        "MARL, maximum power"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
  // The band holds the mean.
  const auto& q100 = summary["figure1"]["curves"]["q100"];
  EXPECT_LE(q100["final_min"].get<double>(), q100["final_mean"].get<double>());
  EXPECT_GE(q100["final_max"].get<double>(), q100["final_mean"].get<double>());
  fs::remove_all(dir);
}

TEST(Figures, AShorterRunKeepsTheScheduleInProportion) {
  nlohmann::json base;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper_tuned.json") >> base;
  base["train"]["epochs"] = 800;
  base["train"]["comm_perfect_epochs"] = 300;
  base["train"]["comm_bonus_start_epoch"] = 300;
  FiguresOptions o;
  o.epochs = 200;
  const auto doc = figures_run_document(base, 3, 25, o);
  EXPECT_EQ(doc["uav"]["count"], 3);
  EXPECT_EQ(doc["targets"]["count"], 25);
  EXPECT_EQ(doc["train"]["epochs"], 200);
  EXPECT_EQ(doc["train"]["comm_perfect_epochs"], 75);
  EXPECT_EQ(doc["train"]["comm_bonus_start_epoch"], 75);
  o.epochs = 800;
  EXPECT_EQ(figures_run_document(base, 5, 100, o)["train"]["comm_perfect_epochs"], 300);
}

TEST(Figures, RejectsABadScenarioBeforeTraining) {
  FiguresOptions o;
  o.config_path = "/nonexistent.json";
  o.out_dir = ::testing::TempDir() + "/figures_bad";
  EXPECT_THROW(run_figures(o), std::exception);
}

TEST(Figures, ABadTrainSectionNamesTheFileBeforeTraining) {
  nlohmann::json d;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> d;
  d["train"]["learning_rate"] = -1;
  const std::string dir = ::testing::TempDir() + "/figures_bad_train_" + std::to_string(::getpid());
  fs::create_directories(dir);
  const std::string config = dir + "/bad.json";
  std::ofstream(config) << d.dump();
  FiguresOptions o;
  o.config_path = config;
  o.out_dir = dir + "/out";
  o.q_values = {25};
  o.m_values = {};
  o.seeds = 1;
  int progress_lines = 0;
  o.progress = [&](const std::string&) { ++progress_lines; };
  try {
    run_figures(o);
    ADD_FAILURE() << "learning_rate = -1 accepted";
  } catch (const sim::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              config + " (run M5_q25_s1): train.learning_rate = -1: expected a number in [1e-8, 1]");
  }
  EXPECT_EQ(progress_lines, 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace isac::train
