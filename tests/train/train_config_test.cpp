// The train section's option table: the docs table is generated from it, every error names
// the key, the value and what was expected (and the file when there is one), the JSON reads
// back to the same config, and the modes are enums with one name each.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "agents/policy/policy.hpp"
#include "agents/scripted/swarm_runner.hpp"
#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

using policy::testing::toy_document;

// The message of the ConfigError that parsing `document`'s train section throws ("" if none).
std::string train_error(const nlohmann::json& document) {
  try {
    parse_train_config(sim::parse_config(document));
  } catch (const sim::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(TrainConfig, DocsTableIsTheOptionTable) {
  std::ifstream in(std::string(ISAC_DOCS_DIR) + "/learning.md");
  ASSERT_TRUE(in) << ISAC_DOCS_DIR "/learning.md";
  std::stringstream docs;
  docs << in.rdbuf();
  const std::string table = train_options_markdown();
  EXPECT_NE(docs.str().find(table), std::string::npos)
      << "docs/learning.md must hold the train options table as train_options_markdown() writes it:\n"
      << table;
}

TEST(TrainConfig, EveryOptionHasOneRowAndOneJsonKey) {
  // MAPPO's JSON has every key; another algorithm's leaves out the keys only MAPPO reads.
  TrainConfig mappo;
  mappo.algorithm = Algorithm::kMappo;
  const nlohmann::json j = train_config_json(mappo);
  EXPECT_EQ(j.size(), train_options().size());
  const nlohmann::json a2c = train_config_json(TrainConfig{});
  for (const TrainOption& o : train_options()) EXPECT_EQ(a2c.contains(o.key), !is_mappo_only_option(o.key)) << o.key;
  const std::string table = train_options_markdown();
  for (const TrainOption& o : train_options()) {
    EXPECT_TRUE(j.contains(o.key)) << o.key;
    EXPECT_NE(table.find("| `" + o.key + "` |"), std::string::npos) << o.key;
    EXPECT_FALSE(o.help.empty()) << o.key;
  }
  // Header, rule and one row per option.
  EXPECT_EQ(static_cast<size_t>(std::count(table.begin(), table.end(), '\n')), 2 + train_options().size());
}

TEST(TrainConfig, ErrorsNameTheKeyTheValueAndTheExpectation) {
  nlohmann::json d = toy_document();
  d["train"]["learning_rate"] = -1;
  EXPECT_EQ(train_error(d), "train.learning_rate = -1: expected a number in [1e-8, 1]");
  d = toy_document();
  d["train"]["learning_rate"] = "fast";
  EXPECT_EQ(train_error(d), "train.learning_rate = \"fast\": expected a number in [1e-8, 1]");
  d = toy_document();
  d["train"]["batch_episodes"] = 2.5;
  EXPECT_EQ(train_error(d), "train.batch_episodes = 2.5: expected an integer in [1, 4096]");
  d = toy_document();
  d["train"]["normalize_advantage"] = 1;
  EXPECT_EQ(train_error(d), "train.normalize_advantage = 1: expected true or false");
  d = toy_document();
  d["train"]["credit"] = "uav";
  EXPECT_EQ(train_error(d), "train.credit = \"uav\": expected one of \"team\", \"agent\"");
  d = toy_document();
  d["train"]["comm"] = "radio";
  EXPECT_EQ(train_error(d), "train.comm = \"radio\": expected one of \"channel\", \"perfect\", \"none\"");
  d = toy_document();
  d["train"]["episodes_per_epoch"] = 7;
  EXPECT_EQ(train_error(d), "train.episodes_per_epoch = 7: expected a multiple of train.batch_episodes = 4");
  d = toy_document();
  d["uav"]["count"] = 1;
  EXPECT_EQ(train_error(d), "uav.count = 1: expected at least 2 for training");
  // An integral floating-point value is an integer.
  d = toy_document();
  d["train"]["epochs"] = 3.0;
  EXPECT_EQ(parse_train_config(sim::parse_config(d)).epochs, 3);
  // With the file it came from.
  d = toy_document();
  d["train"]["gae_lambda"] = 2;
  try {
    parse_train_config(sim::parse_config(d), "runs/toy.json");
    ADD_FAILURE() << "gae_lambda = 2 accepted";
  } catch (const sim::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "runs/toy.json: train.gae_lambda = 2: expected a number in [0, 1]");
  }
}

TEST(TrainConfig, RunTrainingNamesTheFile) {
  const std::string dir = ::testing::TempDir() + "/isac_train_bad_config";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  nlohmann::json d = toy_document();
  d["train"]["comm_bonus"] = -0.5;
  const std::string config = dir + "/bad.json";
  std::ofstream(config) << d.dump();
  RunOptions o;
  o.config_path = config;
  o.out_dir = dir + "/run";
  try {
    run_training(o);
    ADD_FAILURE() << "comm_bonus = -0.5 accepted";
  } catch (const sim::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), config + ": train.comm_bonus = -0.5: expected a number in [0, 1e9]");
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/run/checkpoint.pt"));
  std::filesystem::remove_all(dir);
}

TEST(TrainConfig, JsonReadsBackToTheSameConfig) {
  nlohmann::json d = toy_document();
  d["train"]["credit"] = "agent";
  d["train"]["comm"] = "none";
  d["train"]["novelty_cell_m"] = 40;
  d["train"]["comm_bonus_team"] = true;
  d["train"]["rollout_threads"] = 3;
  const TrainConfig first = parse_train_config(sim::parse_config(d));
  EXPECT_EQ(first.credit, Credit::kAgent);
  EXPECT_EQ(first.comm, policy::CommMode::kNone);
  const nlohmann::json j = train_config_json(first);
  EXPECT_EQ(j.at("credit"), "agent");
  EXPECT_EQ(j.at("comm"), "none");
  EXPECT_EQ(j.at("optimizer"), "rmsprop");
  EXPECT_EQ(j.at("novelty_cell_m"), 40.0);
  EXPECT_TRUE(j.at("batch_episodes").is_number_integer());
  d["train"] = j;
  EXPECT_EQ(train_config_json(parse_train_config(sim::parse_config(d))), j);
}

TEST(TrainConfig, ModeNames) {
  EXPECT_EQ(credit_name(Credit::kTeam), "team");
  EXPECT_EQ(credit_name(Credit::kAgent), "agent");
  EXPECT_EQ(optimizer_name(Optimizer::kRmsprop), "rmsprop");
}

TEST(TrainConfig, ImitationConfigIsTheTunedScenarioWithNoisyBehaviourCloning) {
  // config/paper_imitation.json: the best learned swarm of docs/learning.md ("noisy BC, power
  // too"): the tuned scenario with the sweep inputs, cloning the replanning lawnmower for all
  // its 1600 epochs (twice the tuned run) with half the teacher's moves replaced by random ones.
  nlohmann::json tuned, imitation;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper_tuned.json") >> tuned;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper_imitation.json") >> imitation;
  const TrainConfig t = parse_train_config(sim::parse_config(imitation));
  EXPECT_EQ(t.imitation, Imitation::kReplanningLawnmower);
  EXPECT_EQ(t.epochs, 1600);
  EXPECT_EQ(t.imitation_teacher_epochs, t.epochs);
  EXPECT_EQ(t.imitation_epochs, t.epochs);
  EXPECT_EQ(t.imitation_noise, 0.5);
  EXPECT_TRUE(t.imitation_power);
  EXPECT_EQ(t.imitation_learning_rate, 1e-3);
  EXPECT_EQ(t.entropy_coef, 0);
  EXPECT_EQ(imitation["policy"]["uav_index"], true);
  EXPECT_EQ(imitation["policy"]["step_fraction"], true);
  for (const char* key : {"imitation", "imitation_teacher_epochs", "imitation_epochs", "imitation_noise",
                          "imitation_power", "imitation_learning_rate", "entropy_coef", "epochs"}) {
    imitation["train"].erase(key);
    tuned["train"].erase(key);
  }
  imitation["policy"].erase("uav_index");
  imitation["policy"].erase("step_fraction");
  EXPECT_EQ(imitation, tuned);
}

TEST(TrainConfig, TheShippedImitationModelIsThatRecipesRunAndCoversMoreThanThePaperModel) {
  // models/paper_imitation.pt: `isac train --config config/paper_imitation.json --seed 1`
  // (docs/learning.md, "noisy BC, power too"); on 40 episodes never used in training it covers
  // more than models/paper.pt (0.988 vs 0.899 over 500 in docs/results.md).
  const std::string models = std::string(ISAC_DOCS_DIR) + "/../models";
  nlohmann::json recipe;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper_imitation.json") >> recipe;
  const policy::Policy imitation = policy::Policy::load(models + "/paper_imitation.pt");
  EXPECT_EQ(imitation.trained_config()["train"], recipe["train"]);
  EXPECT_EQ(imitation.trained_config()["policy"], recipe["policy"]);
  const policy::Policy paper = policy::Policy::load(models + "/paper.pt");
  const sim::Model model = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper_tuned.json"));
  const auto coverage = [&](const policy::Policy& p) { return policy::testing::mean_coverage(model, p, 40, 2001); };
  const double a = coverage(imitation), b = coverage(paper);
  EXPECT_GT(a, b + 0.02) << "imitation " << a << ", paper " << b;
}

TEST(TrainConfig, MovingImitationConfigIsTheImitationRecipeOnMovingTargetsWithTheNearestCornerTeacher) {
  // config/moving_imitation.json: config/paper_imitation.json with config/moving.json's
  // targets, cloning the lawnmower sweep started from the nearest corner, one lane per strip.
  nlohmann::json imitation, moving, recipe;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper_imitation.json") >> imitation;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/moving.json") >> moving;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/moving_imitation.json") >> recipe;
  const TrainConfig t = parse_train_config(sim::parse_config(recipe));
  EXPECT_EQ(t.imitation, Imitation::kNearestCornerLawnmower);
  EXPECT_EQ(t.imitation_lane_spacing_m, 200);
  EXPECT_EQ(recipe["targets"], moving["targets"]);
  for (const char* key : {"imitation", "imitation_lane_spacing_m"}) {
    recipe["train"].erase(key);
    imitation["train"].erase(key);
  }
  recipe.erase("targets");
  imitation.erase("targets");
  EXPECT_EQ(recipe, imitation);
}

TEST(TrainConfig, TheShippedMovingModelIsThatRecipesRunAndSensesMoreEachStepThanTheLawnmower) {
  // models/moving_imitation.pt: `isac train --config config/moving_imitation.json --seed 1`;
  // on 40 moving-target episodes never used in training its instantaneous coverage is above
  // the lawnmower's (+1.3 ± 0.06 points over 500 in docs/results.md; the coverage gain, +0.11
  // ± 0.04, is too small to test on 40).
  const std::string models = std::string(ISAC_DOCS_DIR) + "/../models";
  nlohmann::json recipe;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/moving_imitation.json") >> recipe;
  const policy::Policy learned = policy::Policy::load(models + "/moving_imitation.pt");
  EXPECT_EQ(learned.trained_config()["train"], recipe["train"]);
  EXPECT_EQ(learned.trained_config()["policy"], recipe["policy"]);
  EXPECT_EQ(learned.trained_config()["targets"], recipe["targets"]);
  const sim::Model model = sim::make_model(sim::load_config(std::string(ISAC_CONFIG_DIR) + "/moving.json"));
  double learned_instant = 0, lawnmower_instant = 0;
  const auto results =
      policy::run_policy_episodes(model, learned, policy::CommMode::kChannel, policy::PowerMode::kLearned, 40, 2001);
  for (const auto& r : results) learned_instant += r.instant_coverage_mean / results.size();
  for (const auto& r : scripted::run_scripted_episodes(model, "lawnmower", 40, 2001)) {
    lawnmower_instant += r.instant_coverage_mean / results.size();
  }
  EXPECT_GT(learned_instant, lawnmower_instant + 0.005)
      << "learned " << learned_instant << ", lawnmower " << lawnmower_instant;
}

}  // namespace
}  // namespace isac::train
