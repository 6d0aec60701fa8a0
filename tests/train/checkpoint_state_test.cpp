// The training state of a checkpoint: resume names the file and the key of a missing or bad
// counter (Trainer::resume and `isac train --resume`), and restores the saved state of the
// generator that drew the initial weights. Torch: it rewrites checkpoints.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "agents/policy/checkpoint.hpp"
#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;

// The message of what `f` throws (empty when it throws nothing).
template <typename F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Writes to `path` the checkpoint at `source` with its meta object replaced by `meta`.
void rewrite_checkpoint(const std::string& source, const std::string& path, const nlohmann::json& meta,
                        const at::Generator* init_generator = nullptr) {
  const policy::CheckpointReader reader(source);
  policy::Network net = reader.load_network();
  policy::save_checkpoint(path, meta, net, nullptr, init_generator);
}

// 16 draws from the initial-weight generator stored in the checkpoint at `path`.
torch::Tensor stored_generator_draws(const std::string& path) {
  at::Generator generator = policy::make_init_generator(0);
  EXPECT_TRUE(policy::CheckpointReader(path).load_init_generator(generator));
  return torch::empty({16}).uniform_(0, 1, generator);
}

TEST(Checkpoint, ResumeNamesTheFileAndTheMissingOrBadTrainingStateKey) {
  const std::string dir = ::testing::TempDir() + "/isac_ckpt_training_state";
  fs::remove_all(dir);
  const std::string good = dir + "/good.pt", bad = dir + "/bad.pt";
  Trainer(policy::testing::toy_config(), 3).save_checkpoint(good);
  const nlohmann::json meta = policy::CheckpointReader(good).meta();
  ASSERT_EQ(Trainer::resume(good)->epoch(), 0);
  const auto resume_message = [&](const std::function<void(nlohmann::json&)>& change) {
    nlohmann::json m = meta;
    change(m);
    rewrite_checkpoint(good, bad, m);
    return thrown_message([&] { Trainer::resume(bad); });
  };
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m.erase("epoch"); }), bad + ": meta.epoch missing");
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m["epoch"] = "x"; }),
            bad + ": meta.epoch = \"x\": expected an integer from 0");
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m["epoch"] = 1.5; }),
            bad + ": meta.epoch = 1.5: expected an integer from 0");
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m["seed"] = -1; }),
            bad + ": meta.seed = -1: expected an integer from 0");
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m.erase("episodes_done"); }), bad + ": meta.episodes_done missing");
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m["target_epochs"] = nullptr; }),
            bad + ": meta.target_epochs = null: expected an integer from 0");
  EXPECT_EQ(resume_message([](nlohmann::json& m) {
              m["config"]["train"]["batch_episodes"] = "four";
            }).rfind(bad + ": config: ", 0),
            0u);
  // A seed above the largest int64_t is a seed.
  EXPECT_EQ(resume_message([](nlohmann::json& m) { m["seed"] = 0x9e3779b97f4a7c15ull; }), "");
  EXPECT_EQ(Trainer::resume(bad)->seed(), 0x9e3779b97f4a7c15ull);
  fs::remove_all(dir);
}

TEST(Checkpoint, TrainResumeNamesTheFileAndTheMissingKey) {
  const std::string dir = ::testing::TempDir() + "/isac_train_resume_bad_state";
  fs::remove_all(dir);
  const std::string run = dir + "/run", good = dir + "/good.pt", log = dir + "/resume.log";
  Trainer(policy::testing::toy_config(), 3).save_checkpoint(good);
  nlohmann::json meta = policy::CheckpointReader(good).meta();
  meta.erase("episodes_done");
  rewrite_checkpoint(good, checkpoint_path(run), meta);
  const std::string command = std::string(ISAC_BINARY) + " train --resume " + run + " --epochs 1 > " + log + " 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 0);
  std::ifstream in(log);
  const std::string output((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(output.find(checkpoint_path(run) + ": meta.episodes_done missing"), std::string::npos) << output;
  fs::remove_all(dir);
}

TEST(Checkpoint, ResumeRestoresTheSavedInitialWeightGenerator) {
  // A checkpoint saved right after construction holds the generator that drew the weights;
  // resume takes the stored state (here one that differs from what the seed gives) and the
  // next checkpoint holds it again.
  const std::string dir = ::testing::TempDir() + "/isac_ckpt_trainer_generator";
  fs::remove_all(dir);
  const std::string fresh = dir + "/fresh.pt", moved = dir + "/moved.pt", again = dir + "/again.pt";
  Trainer(policy::testing::toy_config(), 3).save_checkpoint(fresh);
  at::Generator other = policy::make_init_generator(12345);
  rewrite_checkpoint(fresh, moved, policy::CheckpointReader(fresh).meta(), &other);
  ASSERT_FALSE(torch::equal(stored_generator_draws(moved), stored_generator_draws(fresh)));
  Trainer::resume(moved)->save_checkpoint(again);
  EXPECT_TRUE(torch::equal(stored_generator_draws(again), stored_generator_draws(moved)));
  Trainer::resume(fresh)->save_checkpoint(again);
  EXPECT_TRUE(torch::equal(stored_generator_draws(again), stored_generator_draws(fresh)));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace isac::train
