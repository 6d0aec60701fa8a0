// isac figures at toy size: every file it promises, with the documented columns and keys;
// the moving-target figures and the scripted reference levels against a direct evaluation
// of the same scenario and seeds (in process and by `isac eval`); bad --moving-config files;
// the clustered and corridor scenarios alone (--only), motion_text's labels, --only's checks.
#include "services/train/figures.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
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

nlohmann::json read_json(const std::string& path) {
  nlohmann::json doc;
  std::ifstream(path) >> doc;
  return doc;
}

// The CSV's cells of column `column` (by header name) in its data rows.
std::vector<double> csv_column(const fs::path& p, const std::string& column) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream cells(line); std::getline(cells, line, ',');) header.push_back(line);
  const auto at = std::find(header.begin(), header.end(), column);
  EXPECT_NE(at, header.end()) << column << " not in " << p;
  std::vector<double> values;
  if (at == header.end()) return values;
  const size_t index = static_cast<size_t>(at - header.begin());
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::stringstream row(line); std::getline(row, line, ',');) cells.push_back(line);
    values.push_back(std::stod(cells.at(index)));
  }
  return values;
}

// The mean over seeds first_seed.. of each seed's mean coverage and instant coverage of a
// scripted policy, computed here without the figures' code.
std::pair<double, double> direct_level(const sim::Model& model, const std::string& policy, uint64_t first_seed,
                                       int seeds, int episodes) {
  double coverage = 0, instant = 0;
  for (int s = 0; s < seeds; ++s) {
    const auto results = scripted::run_scripted_episodes(model, policy, episodes, first_seed + s);
    double c = 0, i = 0;
    for (const auto& r : results) {
      c += r.coverage;
      i += r.instant_coverage_mean;
    }
    coverage += c / episodes;
    instant += i / episodes;
  }
  return {coverage / seeds, instant / seeds};
}

// The model of `doc` with M UAVs and q targets.
sim::Model model_of(nlohmann::json doc, int num_uavs, int num_targets) {
  doc["uav"]["count"] = num_uavs;
  doc["targets"]["count"] = num_targets;
  return sim::make_model(sim::parse_config(doc));
}

// Exit status and stderr+stdout of a shell command.
std::pair<int, std::string> run_shell(const std::string& command, const std::string& log) {
  const int status = std::system((command + " > " + log + " 2>&1").c_str());
  std::ifstream in(log);
  const std::string output((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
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
  // Runs: (5, 25), (5, 100), (3, 100), two seeds each, two epochs each; one line per
  // scenario of Figure 1's reference levels (q = 25, 100).
  EXPECT_EQ(progress_lines, 3 * 2 * 2 + 2);
  EXPECT_EQ(first_line(dir / "fig1_coverage.csv"),
            "epoch,q25_mean,q25_min,q25_max,q100_mean,q100_min,q100_max,q25_random,q25_greedy,q25_lawnmower,"
            "q100_random,q100_greedy,q100_lawnmower");
  EXPECT_EQ(lines(dir / "fig1_coverage.csv"), 1 + 2);
  EXPECT_EQ(first_line(dir / "fig2_reward.csv"), "epoch,M3_mean,M3_min,M3_max,M5_mean,M5_min,M5_max");
  EXPECT_TRUE(fs::exists(dir / "fig3_efficiency.csv"));
  // Without a moving-target scenario, no moving figures.
  EXPECT_FALSE(fs::exists(dir / "fig4_moving_coverage.csv"));
  EXPECT_FALSE(summary.contains("figure4"));
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    for (const char* png : {"fig1_coverage.png", "fig2_reward.png", "fig3_efficiency.png"}) {
      EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
    }
    std::ifstream gp(dir / "fig1_coverage.gp");
    const std::string script((std::istreambuf_iterator<char>(gp)), std::istreambuf_iterator<char>());
    // q100's lawnmower level: column 1 + 3 * 2 + 6, dashed, in q100's colour.
    EXPECT_NE(script.find("using 1:13 with lines lw 1.5 dt 4 lc 2 title 'q100 lawnmower'"), std::string::npos)
        << script;
  }
  // Figure 1's reference levels are those of a direct evaluation of the same scenario on the
  // same evaluation seeds, in the summary (fractions) and in every CSV row (percent).
  nlohmann::json paper = read_json(o.config_path);
  for (int q : {25, 100}) {
    const sim::Model model = model_of(paper, 5, q);
    // Built piecewise: GCC 12 warns (-Wrestrict) on "literal" + std::to_string(..).
    const std::string q_text = std::to_string(q), scenario = std::string("M5_q") + q_text;
    for (const std::string& policy : scripted::scripted_baseline_names()) {
      const auto [coverage, instant] = direct_level(model, policy, kFiguresFirstEvalSeed, 2, 1);
      const auto& level = summary["reference_levels"]["scenarios"][scenario][policy];
      EXPECT_NEAR(level["coverage"].get<double>(), coverage, 1e-12) << scenario << " " << policy;
      EXPECT_NEAR(level["instant_coverage"].get<double>(), instant, 1e-12) << scenario << " " << policy;
      for (double cell : csv_column(dir / "fig1_coverage.csv", std::string("q") + q_text + "_" + policy)) {
        EXPECT_NEAR(cell, 100 * coverage, 1e-3) << scenario << " " << policy;
      }
    }
  }
  EXPECT_EQ(summary["reference_levels"]["first_seed"], kFiguresFirstEvalSeed);
  EXPECT_EQ(summary["figure1"]["references"].size(), 2u * 3u);
  EXPECT_NE(summary["figure1"]["measure"].get<std::string>().find("sensed at least once"), std::string::npos);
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

TEST(Figures, TheMovingTargetScenarioHasItsFiguresAndTheBaselinesOfItsOwnTargets) {
  FiguresOptions o;
  o.config_path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  o.moving_config_path = std::string(ISAC_CONFIG_DIR) + "/moving.json";
  o.out_dir = ::testing::TempDir() + "/figures_moving_" + std::to_string(::getpid());
  o.epochs = 2;
  o.seeds = 2;
  o.episodes_per_epoch = 5;
  o.q_values = {100};
  o.m_values = {};
  o.eval_seeds = 2;
  o.eval_episodes = 2;
  std::vector<std::string> progress;
  o.progress = [&](const std::string& line) { progress.push_back(line); };
  const auto summary = run_figures(o);
  const fs::path dir(o.out_dir);
  // Runs: (5, 100) static and moving, two seeds, two epochs each; two reference lines.
  EXPECT_EQ(progress.size(), 2u * 2u * 2u + 2u);
  EXPECT_TRUE(fs::exists(dir / "runs/moving_M5_q100_s2/checkpoint.pt"));
  for (const char* csv : {"fig4_moving_coverage.csv", "fig5_moving_instant_coverage.csv"}) {
    EXPECT_EQ(first_line(dir / csv),
              "epoch,moving_mean,moving_min,moving_max,moving_random,moving_greedy,moving_lawnmower")
        << csv;
    EXPECT_EQ(lines(dir / csv), 1 + 2) << csv;
  }
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    for (const char* png : {"fig4_moving_coverage.png", "fig5_moving_instant_coverage.png"}) {
      EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
    }
  }
  // The scenario written for `isac eval` is the base one with moving.json's targets.
  const nlohmann::json moving_targets = read_json(o.moving_config_path)["targets"];
  const nlohmann::json scenario_doc = read_json((dir / "scenarios/moving_M5_q100.json").string());
  EXPECT_EQ(scenario_doc["targets"], moving_targets);
  EXPECT_EQ(scenario_doc["area"], read_json(o.config_path)["area"]);
  // The reference levels are a direct evaluation of paper.json with moving.json's targets on
  // the evaluation seeds, and differ from the static scenario's (the targets do move).
  nlohmann::json moving_doc = read_json(o.config_path);
  moving_doc["targets"] = moving_targets;
  const sim::Model moving_model = model_of(moving_doc, 5, 100);
  const auto& levels = summary["reference_levels"]["scenarios"];
  for (const std::string& policy : scripted::scripted_baseline_names()) {
    const auto [coverage, instant] = direct_level(moving_model, policy, kFiguresFirstEvalSeed, 2, 2);
    const auto& level = levels["moving_M5_q100"][policy];
    EXPECT_NEAR(level["coverage"].get<double>(), coverage, 1e-12) << policy;
    EXPECT_NEAR(level["instant_coverage"].get<double>(), instant, 1e-12) << policy;
    EXPECT_NE(level["instant_coverage"].get<double>(), levels["M5_q100"][policy]["instant_coverage"].get<double>())
        << policy;
    for (double cell : csv_column(dir / "fig4_moving_coverage.csv", "moving_" + policy)) {
      EXPECT_NEAR(cell, 100 * coverage, 1e-3) << policy;
    }
    for (double cell : csv_column(dir / "fig5_moving_instant_coverage.csv", "moving_" + policy)) {
      EXPECT_NEAR(cell, 100 * instant, 1e-3) << policy;
    }
  }
  // `isac eval --policy lawnmower` on the written scenario, one call per evaluation seed, gives
  // the same level.
  double eval_coverage = 0, eval_instant = 0;
  for (uint64_t seed : {kFiguresFirstEvalSeed, kFiguresFirstEvalSeed + 1}) {
    const auto [status, output] =
        run_shell(std::string(ISAC_BINARY) + " eval --policy lawnmower --episodes 2 --json" + " --seed " +
                      std::to_string(seed) + " --config " + (dir / "scenarios/moving_M5_q100.json").string(),
                  (dir / "eval.log").string());
    ASSERT_EQ(status, 0) << output;
    const auto eval = nlohmann::json::parse(output);
    eval_coverage += eval["coverage_mean"].get<double>() / 2;
    eval_instant += eval["instant_coverage_mean"].get<double>() / 2;
  }
  EXPECT_NEAR(levels["moving_M5_q100"]["lawnmower"]["coverage"].get<double>(), eval_coverage, 1e-12);
  EXPECT_NEAR(levels["moving_M5_q100"]["lawnmower"]["instant_coverage"].get<double>(), eval_instant, 1e-12);
  // The summary's moving entry: the final values of both curves, with their band, and the measures.
  ASSERT_TRUE(summary.contains("moving"));
  EXPECT_EQ(summary["moving"]["config"], o.moving_config_path);
  for (const char* measure : {"coverage", "instant_coverage"}) {
    const auto& final_values = summary["moving"][measure];
    EXPECT_LE(final_values["final_min"].get<double>(), final_values["final_mean"].get<double>()) << measure;
    EXPECT_GE(final_values["final_max"].get<double>(), final_values["final_mean"].get<double>()) << measure;
    EXPECT_GT(final_values["final_mean"].get<double>(), 0.0) << measure;
  }
  EXPECT_EQ(summary["moving"]["instant_coverage"], summary["figure5"]["curves"]["moving"]);
  // The comparison on the moving targets: the trained moving policies and the baselines, whose
  // rows are the reference levels (the same seeds and episodes).
  EXPECT_EQ(lines(dir / "comparison_moving.csv"), 1 + 7);
  EXPECT_EQ(first_line(dir / "comparison_moving.md").rfind("| policy (moving targets, M = 5, q = 100) |", 0), 0u);
  ASSERT_EQ(summary["comparison_moving"].size(), 7u);
  for (const auto& row : summary["comparison_moving"]) {
    const std::string policy = row["policy"].get<std::string>();
    if (!scripted::is_scripted_policy(policy)) continue;
    EXPECT_NEAR(row["coverage_mean"].get<double>(), levels["moving_M5_q100"][policy]["coverage"].get<double>(), 1e-12);
    EXPECT_NEAR(row["instant_coverage_mean"].get<double>(),
                levels["moving_M5_q100"][policy]["instant_coverage"].get<double>(), 1e-12);
  }
  EXPECT_NE(summary["figure5"]["measure"].get<std::string>().find("instant_coverage: share of targets sensed per step"),
            std::string::npos);
  fs::remove_all(dir);
}

// run_figures with moving.json (or the targets file `field`) replaced by `moving_file`;
// expects a sim::ConfigError before any training and returns its message.
std::string moving_config_error(const std::string& moving_file,
                                std::string FiguresOptions::*field = &FiguresOptions::moving_config_path) {
  FiguresOptions o;
  o.config_path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  o.*field = moving_file;
  o.out_dir = ::testing::TempDir() + "/figures_bad_moving_" + std::to_string(::getpid());
  o.q_values = {25};
  o.m_values = {};
  o.seeds = 1;
  int progress_lines = 0;
  o.progress = [&](const std::string&) { ++progress_lines; };
  std::string message;
  try {
    run_figures(o);
    ADD_FAILURE() << moving_file << " accepted";
  } catch (const sim::ConfigError& e) {
    message = e.what();
  }
  EXPECT_EQ(progress_lines, 0) << moving_file;
  EXPECT_FALSE(fs::exists(o.out_dir + "/runs")) << moving_file;
  fs::remove_all(o.out_dir);
  return message;
}

TEST(Figures, AMissingOrInvalidMovingConfigNamesTheFileBeforeTraining) {
  const std::string dir = ::testing::TempDir() + "/figures_moving_files_" + std::to_string(::getpid());
  fs::create_directories(dir);
  const std::string missing = dir + "/missing.json";
  EXPECT_EQ(moving_config_error(missing).rfind(missing + ": cannot open file", 0), 0u) << moving_config_error(missing);
  const std::string no_targets = dir + "/no_targets.json";
  std::ofstream(no_targets) << R"({"area": {"width_m": 1000}})";
  EXPECT_EQ(moving_config_error(no_targets),
            no_targets + ": targets: expected an object (the moving-target scenario's targets section)");
  nlohmann::json moving = read_json(std::string(ISAC_CONFIG_DIR) + "/moving.json");
  moving["targets"]["motion"] = "teleport";
  const std::string bad_motion = dir + "/bad_motion.json";
  std::ofstream(bad_motion) << moving.dump();
  const std::string message = moving_config_error(bad_motion);
  EXPECT_EQ(message.rfind(bad_motion + " (its targets on the base scenario): targets.motion", 0), 0u) << message;
  EXPECT_NE(message.find("random_waypoint"), std::string::npos) << message;
  const std::string not_json = dir + "/not_json.json";
  std::ofstream(not_json) << "{ targets";
  EXPECT_EQ(moving_config_error(not_json).rfind(not_json + ":", 0), 0u) << moving_config_error(not_json);
  fs::remove_all(dir);
}

TEST(Figures, IsacFiguresRefusesAMissingMovingConfigNamingIt) {
  const std::string dir = ::testing::TempDir() + "/figures_cli_moving_" + std::to_string(::getpid());
  fs::create_directories(dir);
  const std::string missing = dir + "/nowhere/moving.json";
  const auto [status, output] =
      run_shell(std::string(ISAC_BINARY) + " figures --quick --epochs 1 --seeds 1 --out " + dir + "/out" +
                    " --config " + ISAC_CONFIG_DIR + "/paper.json --moving-config " + missing,
                dir + "/figures.log");
  EXPECT_EQ(status, 1) << output;
  EXPECT_NE(output.find(missing + ": cannot open file"), std::string::npos) << output;
  EXPECT_EQ(output.find("epoch"), std::string::npos) << output;
  fs::remove_all(dir);
}

TEST(Figures, FiveTrainingSeedsByDefault) { EXPECT_EQ(FiguresOptions{}.seeds, 5); }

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

// The targets section of config/<name>.json.
nlohmann::json targets_of(const std::string& name) {
  return read_json(std::string(ISAC_CONFIG_DIR) + "/" + name + ".json")["targets"];
}

// One targets scenario of a run_figures summary: its two figures' CSVs (columns and rows), its
// reference levels against a direct evaluation of paper.json with config/<name>.json's targets
// (seeds from kFiguresFirstEvalSeed, `seeds` x `episodes`), its summary entry and comparison.
void expect_targets_scenario(const fs::path& dir, const nlohmann::json& summary, const std::string& name,
                             const std::string& coverage_csv, const std::string& instant_csv,
                             const std::string& heading, int seeds, int episodes) {
  for (const std::string& csv : {coverage_csv, instant_csv}) {
    EXPECT_EQ(first_line(dir / csv), "epoch," + name + "_mean," + name + "_min," + name + "_max," + name + "_random," +
                                         name + "_greedy," + name + "_lawnmower");
    EXPECT_EQ(lines(dir / csv), 1 + 2) << csv;
  }
  const std::string scenario = name + "_M5_q100";
  EXPECT_TRUE(fs::exists(dir / "runs" / (scenario + "_s1") / "checkpoint.pt")) << name;
  EXPECT_EQ(read_json((dir / "scenarios" / (scenario + ".json")).string())["targets"], targets_of(name));
  nlohmann::json doc = read_json(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  doc["targets"] = targets_of(name);
  const sim::Model model = model_of(doc, 5, 100);
  const auto& levels = summary["reference_levels"]["scenarios"][scenario];
  for (const std::string& policy : scripted::scripted_baseline_names()) {
    const auto [coverage, instant] = direct_level(model, policy, kFiguresFirstEvalSeed, seeds, episodes);
    EXPECT_NEAR(levels[policy]["coverage"].get<double>(), coverage, 1e-12) << name << " " << policy;
    EXPECT_NEAR(levels[policy]["instant_coverage"].get<double>(), instant, 1e-12) << name << " " << policy;
    for (double cell : csv_column(dir / coverage_csv, name + "_" + policy)) EXPECT_NEAR(cell, 100 * coverage, 1e-3);
    for (double cell : csv_column(dir / instant_csv, name + "_" + policy)) EXPECT_NEAR(cell, 100 * instant, 1e-3);
  }
  const auto& entry = summary[name];
  EXPECT_EQ(entry["config"], std::string(ISAC_CONFIG_DIR) + "/" + name + ".json");
  EXPECT_EQ(entry["scenario"], scenario);
  EXPECT_EQ(entry["motion"], motion_text(doc));
  for (const char* measure : {"coverage", "instant_coverage"}) {
    EXPECT_LE(entry[measure]["final_min"].get<double>(), entry[measure]["final_mean"].get<double>()) << measure;
    EXPECT_GE(entry[measure]["final_max"].get<double>(), entry[measure]["final_mean"].get<double>()) << measure;
    EXPECT_GT(entry[measure]["final_mean"].get<double>(), 0.0) << name << " " << measure;
  }
  const std::string comparison = "comparison_" + name;
  EXPECT_EQ(lines(dir / (comparison + ".csv")), 1 + 7);
  EXPECT_EQ(first_line(dir / (comparison + ".md")).rfind("| policy (" + heading + ", M = 5, q = 100) |", 0), 0u);
  ASSERT_EQ(summary[comparison].size(), 7u) << name;
  for (const auto& row : summary[comparison]) {
    const std::string policy = row["policy"].get<std::string>();
    if (!scripted::is_scripted_policy(policy)) continue;
    EXPECT_NEAR(row["coverage_mean"].get<double>(), levels[policy]["coverage"].get<double>(), 1e-12) << policy;
    EXPECT_NEAR(row["instant_coverage_mean"].get<double>(), levels[policy]["instant_coverage"].get<double>(), 1e-12);
  }
}

TEST(Figures, OnlyTheClusteredAndCorridorScenariosRunTheirFiguresAndTables) {
  FiguresOptions o;
  o.config_path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  o.moving_config_path = std::string(ISAC_CONFIG_DIR) + "/moving.json";
  o.clusters_config_path = std::string(ISAC_CONFIG_DIR) + "/clusters.json";
  o.corridors_config_path = std::string(ISAC_CONFIG_DIR) + "/corridors.json";
  o.groups = figures_groups_from_list("clusters,corridors");
  o.out_dir = ::testing::TempDir() + "/figures_clusters_" + std::to_string(::getpid());
  o.epochs = 2;
  o.seeds = 1;
  o.episodes_per_epoch = 5;
  o.q_values = {25, 100};
  o.eval_seeds = 1;
  o.eval_episodes = 2;
  std::vector<std::string> progress;
  o.progress = [&](const std::string& line) { progress.push_back(line); };
  const auto summary = run_figures(o);
  const fs::path dir(o.out_dir);
  // Two runs (one seed, two epochs each) and two reference lines: nothing of the paper's
  // figures or of the moving targets, though their settings are given.
  EXPECT_EQ(progress.size(), 2u * 2u + 2u);
  EXPECT_EQ(progress.front().rfind("reference clusters_M5_q100 ", 0), 0u) << progress.front();
  for (const char* absent : {"fig1_coverage.csv", "fig4_moving_coverage.csv", "comparison.csv", "comparison_moving.csv",
                             "runs/M5_q100_s1", "scenarios/M5_q25.json"}) {
    EXPECT_FALSE(fs::exists(dir / absent)) << absent;
  }
  for (const char* key : {"figure1", "figure2", "figure4", "moving", "comparison", "comparison_moving"}) {
    EXPECT_FALSE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["reference_levels"]["scenarios"].size(), 2u);
  expect_targets_scenario(dir, summary, "clusters", "fig6_clusters_coverage.csv", "fig7_clusters_instant_coverage.csv",
                          "clustered targets", 1, 2);
  expect_targets_scenario(dir, summary, "corridors", "fig8_corridors_coverage.csv",
                          "fig9_corridors_instant_coverage.csv", "corridor targets", 1, 2);
  EXPECT_EQ(summary["clusters"]["motion"], "4 clusters, spread 60 m, centres drawn per episode; static");
  EXPECT_EQ(summary["corridors"]["motion"], "corridors, 3 lanes 40 m wide, 5-15 m/s");
  EXPECT_EQ(summary["clusters"]["coverage"], summary["figure6"]["curves"]["clusters"]);
  EXPECT_EQ(summary["corridors"]["instant_coverage"], summary["figure9"]["curves"]["corridors"]);
  EXPECT_NE(summary["figure7"]["measure"].get<std::string>().find("instant_coverage: share"), std::string::npos);
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    for (const char* png : {"fig6_clusters_coverage.png", "fig7_clusters_instant_coverage.png",
                            "fig8_corridors_coverage.png", "fig9_corridors_instant_coverage.png"}) {
      EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
    }
  }
  fs::remove_all(dir);
}

TEST(Figures, MotionTextNamesEachPlacementAndMotion) {
  const nlohmann::json paper = read_json(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  auto with = [&](const nlohmann::json& targets) {
    nlohmann::json doc = paper;
    doc["targets"] = targets;
    return doc;
  };
  EXPECT_EQ(motion_text(paper), "static");
  EXPECT_EQ(motion_text(with(targets_of("moving"))), "random_waypoint, 5-15 m/s, pauses 0-10 s");
  EXPECT_EQ(motion_text(with(targets_of("moving")), true), "random waypoint 5-15 m/s");
  EXPECT_EQ(motion_text(with(targets_of("corridors"))), "corridors, 3 lanes 40 m wide, 5-15 m/s");
  EXPECT_EQ(motion_text(with(targets_of("corridors")), true), "3 corridors 40 m wide, 5-15 m/s");
  EXPECT_EQ(motion_text(with(targets_of("clusters"))), "4 clusters, spread 60 m, centres drawn per episode; static");
  EXPECT_EQ(motion_text(with(targets_of("clusters")), true),
            "4 clusters of spread 60 m, centres drawn per episode, static");
  nlohmann::json patrol = paper["targets"];
  patrol["motion"] = "patrol";
  patrol["speed_mps"] = 8;
  patrol["patrol_loops_m"] = {300, 300, 100, 700, 700, 150};
  EXPECT_EQ(motion_text(with(patrol)), "patrol, 2 loops, 8 m/s");
  EXPECT_EQ(motion_text(with(patrol), true), "2 patrol loops, 8 m/s");
  patrol["patrol_loops_m"] = {500, 500, 200};
  EXPECT_EQ(motion_text(with(patrol), true), "1 patrol loop, 8 m/s");
  nlohmann::json fixed = paper["targets"];
  fixed["placement"] = "clusters";
  fixed["cluster_count"] = 2;
  fixed["cluster_spread_m"] = 30;
  fixed["cluster_centers_m"] = {200, 200, 800, 800};
  fixed["motion"] = "random_waypoint";
  fixed["speed_mps"] = 5;
  EXPECT_EQ(motion_text(with(fixed)), "2 clusters, spread 30 m, fixed centres; random_waypoint, 5 m/s, no pauses");
  // Titles carry no underscore (gnuplot's enhanced text would make a subscript of it).
  for (const auto& t : {targets_of("moving"), targets_of("corridors"), targets_of("clusters"), patrol, fixed}) {
    EXPECT_EQ(motion_text(with(t), true).find('_'), std::string::npos) << motion_text(with(t), true);
  }
}

TEST(Figures, OnlyTakesACommaListOfTheFourGroups) {
  const FiguresGroups paper = figures_groups_from_list("paper");
  EXPECT_TRUE(paper.paper && !paper.moving && !paper.clusters && !paper.corridors);
  const FiguresGroups two = figures_groups_from_list("corridors,clusters");
  EXPECT_TRUE(!two.paper && !two.moving && two.clusters && two.corridors);
  const FiguresGroups all = figures_groups_from_list("paper,moving,clusters,corridors");
  EXPECT_TRUE(all.paper && all.moving && all.clusters && all.corridors);
  for (const std::string bad : {"bogus", "", "paper,", "clusters corridors", "Paper"}) {
    try {
      figures_groups_from_list(bad);
      ADD_FAILURE() << "\"" << bad << "\" accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("expected a comma list of paper, moving, clusters, corridors"),
                std::string::npos)
          << e.what();
    }
  }
  // isac figures names the flag, the bad name and the allowed ones (usage error, exit 2) before any work.
  const std::string dir = ::testing::TempDir() + "/figures_cli_only_" + std::to_string(::getpid());
  fs::create_directories(dir);
  const auto [status, output] =
      run_shell(std::string(ISAC_BINARY) + " figures --epochs 1 --seeds 1 --out " + dir + "/out --only clusters,bogus",
                dir + "/figures.log");
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("--only: unknown group \"bogus\" in \"clusters,bogus\": expected a comma list of paper, "
                        "moving, clusters, corridors"),
            std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir + "/out"));
  fs::remove_all(dir);
  // A targets group without its file has no runs; nothing at all to run is an error.
  FiguresOptions o;
  o.config_path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  o.out_dir = dir;
  o.groups = figures_groups_from_list("moving,clusters");
  EXPECT_THROW(run_figures(o), sim::ConfigError);
  EXPECT_FALSE(fs::exists(dir));
}

TEST(Figures, AClustersOrCorridorsConfigWithoutTargetsNamesItsScenario) {
  const std::string dir = ::testing::TempDir() + "/figures_targets_files_" + std::to_string(::getpid());
  fs::create_directories(dir);
  const std::string no_targets = dir + "/no_targets.json";
  std::ofstream(no_targets) << R"({"area": {"width_m": 1000}})";
  EXPECT_EQ(moving_config_error(no_targets, &FiguresOptions::clusters_config_path),
            no_targets + ": targets: expected an object (the clustered-target scenario's targets section)");
  EXPECT_EQ(moving_config_error(no_targets, &FiguresOptions::corridors_config_path),
            no_targets + ": targets: expected an object (the corridor-target scenario's targets section)");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace isac::train
