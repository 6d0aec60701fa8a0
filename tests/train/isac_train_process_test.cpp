// The `isac train` and `isac eval` programs run as processes on a toy scenario: a SIGKILLed
// run loses at most one epoch and resumes, a run folder is never overwritten and is owned by
// one process until it dies (racing starts: exactly one wins), and eval plays a checkpoint
// with every ablation (comm, power, actions) and refuses what does not apply.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;
using policy::testing::toy_document;

// Runs the isac binary with `args`, returning its pid (stdout and stderr to `log`).
pid_t spawn_isac(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> argv{const_cast<char*>(ISAC_BINARY)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(ISAC_BINARY, argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Epoch numbers of the data rows of a run's log.csv.
std::vector<int> logged_epochs(const std::string& dir) {
  std::ifstream in(dir + "/log.csv");
  std::string line;
  std::vector<int> epochs;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (!line.empty()) epochs.push_back(std::atoi(line.c_str()));
  }
  return epochs;
}

TEST(IsacTrain, SigkillLosesAtMostOneEpochAndResumeCompletes) {
  const std::string dir = ::testing::TempDir() + "/isac_sigkill";
  fs::remove_all(dir);
  fs::create_directories(dir);
  nlohmann::json d = toy_document();
  d["train"]["episodes_per_epoch"] = 24;
  const std::string config = dir + "/toy.json";
  std::ofstream(config) << d.dump();
  const std::string out = dir + "/run";
  const pid_t pid = spawn_isac({"train", "--config", config, "--out", out, "--epochs", "100000"}, dir + "/a.log");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (logged_epochs(out).size() < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const size_t logged = logged_epochs(out).size();
  ASSERT_GE(logged, 3u);
  const int saved = Trainer::resume(out + "/checkpoint.pt")->epoch();
  // The checkpoint is at most one epoch behind what the log shows (the row of epoch e is
  // written just before its checkpoint); the epoch running at the kill is the one lost.
  EXPECT_GE(saved, static_cast<int>(logged) - 1);
  EXPECT_LE(saved, static_cast<int>(logged));
  const int target = saved + 2;
  const pid_t again = spawn_isac({"train", "--resume", out, "--epochs", std::to_string(target)}, dir + "/b.log");
  ASSERT_EQ(wait_exit(again), 0);
  std::vector<int> expected(target);
  for (int e = 0; e < target; ++e) expected[e] = e + 1;
  EXPECT_EQ(logged_epochs(out), expected);
  EXPECT_EQ(Trainer::resume(out + "/checkpoint.pt")->epoch(), target);
  fs::remove_all(dir);
}

TEST(IsacTrain, RefusesToOverwriteARun) {
  const std::string dir = ::testing::TempDir() + "/isac_overwrite";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string config = dir + "/toy.json";
  std::ofstream(config) << toy_document().dump();
  ASSERT_EQ(
      wait_exit(spawn_isac({"train", "--config", config, "--out", dir + "/run", "--epochs", "1"}, dir + "/a.log")), 0);
  EXPECT_EQ(
      wait_exit(spawn_isac({"train", "--config", config, "--out", dir + "/run", "--epochs", "1"}, dir + "/b.log")), 1);
  fs::remove_all(dir);
}

// Whole text of a file ("" when absent).
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(IsacTrain, ARunFolderIsOwnedByOneProcessUntilItDies) {
  const std::string dir = ::testing::TempDir() + "/isac_run_lock";
  fs::remove_all(dir);
  fs::create_directories(dir);
  nlohmann::json d = toy_document();
  d["train"]["episodes_per_epoch"] = 24;
  const std::string config = dir + "/toy.json";
  std::ofstream(config) << d.dump();
  const std::string out = dir + "/run";
  const pid_t first = spawn_isac({"train", "--config", config, "--out", out, "--epochs", "100000"}, dir + "/a.log");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (logged_epochs(out).empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(logged_epochs(out).empty()) << read_text(dir + "/a.log");
  // While the first one runs, a --resume and a second --out of its folder refuse, naming it.
  const std::string holder = "pid " + std::to_string(first);
  // (--epochs 1: were the folder not locked, this would end at once with exit 0, not hang.)
  EXPECT_EQ(wait_exit(spawn_isac({"train", "--resume", out, "--epochs", "1"}, dir + "/b.log")), 1);
  EXPECT_NE(read_text(dir + "/b.log").find(holder), std::string::npos) << read_text(dir + "/b.log");
  EXPECT_NE(read_text(dir + "/b.log").find("is in use by another run"), std::string::npos);
  EXPECT_EQ(wait_exit(spawn_isac({"train", "--config", config, "--out", out, "--epochs", "1"}, dir + "/c.log")), 1);
  EXPECT_NE(read_text(dir + "/c.log").find(holder), std::string::npos) << read_text(dir + "/c.log");
  EXPECT_EQ(read_text(out + "/.lock").find(holder), 0u) << read_text(out + "/.lock");
  ASSERT_EQ(kill(first, SIGKILL), 0);
  int status = 0;
  waitpid(first, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  // The kernel released the lock with the killed process: the run resumes.
  const int target = Trainer::resume(out + "/checkpoint.pt")->epoch() + 1;
  EXPECT_EQ(wait_exit(spawn_isac({"train", "--resume", out, "--epochs", std::to_string(target)}, dir + "/d.log")), 0)
      << read_text(dir + "/d.log");
  EXPECT_EQ(Trainer::resume(out + "/checkpoint.pt")->epoch(), target);
  fs::remove_all(dir);
}

TEST(IsacTrain, RacingOutsOfOneFolderExactlyOneWins) {
  const std::string dir = ::testing::TempDir() + "/isac_run_race";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string config = dir + "/toy.json";
  std::ofstream(config) << toy_document().dump();
  const std::string out = dir + "/run";
  // Four at once, so that without the lock two of them would likely both find no run yet.
  constexpr int kRacers = 4;
  std::vector<pid_t> pids;
  for (int i = 0; i < kRacers; ++i) {
    pids.push_back(spawn_isac({"train", "--config", config, "--out", out, "--epochs", "2"},
                              dir + "/" + std::to_string(i) + ".log"));
  }
  int winners = 0;
  for (int i = 0; i < kRacers; ++i) {
    const int code = wait_exit(pids[i]);
    const std::string log = read_text(dir + "/" + std::to_string(i) + ".log");
    EXPECT_TRUE(code == 0 || code == 1) << log;
    if (code == 0) ++winners;
    // A loser either found the winner's lock or, had the winner finished already, its run.
    if (code == 1) {
      EXPECT_TRUE(log.find("is in use by another run") != std::string::npos ||
                  log.find("already holds a run") != std::string::npos)
          << log;
    }
  }
  EXPECT_EQ(winners, 1);
  // The winner's run alone is on disk: one header, epochs 1 and 2.
  EXPECT_EQ(logged_epochs(out), (std::vector<int>{1, 2}));
  EXPECT_EQ(Trainer::resume(out + "/checkpoint.pt")->epoch(), 2);
  fs::remove_all(dir);
}

TEST(IsacEval, PlaysACheckpointWithEveryAblation) {
  const std::string dir = ::testing::TempDir() + "/isac_eval_ckpt";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string config = dir + "/toy.json";
  std::ofstream(config) << toy_document().dump();
  {
    Trainer t(policy::testing::toy_config(), 2);
    t.run_update();
    t.save_checkpoint(dir + "/checkpoint.pt");
  }
  for (const std::string comm : {"channel", "none", "perfect"}) {
    for (const std::string power : {"learned", "max"}) {
      const std::string log = dir + "/eval.json";
      ASSERT_EQ(wait_exit(spawn_isac({"eval", "--config", config, "--policy", dir + "/checkpoint.pt", "--comm", comm,
                                      "--power", power, "--episodes", "3", "--seed", "9", "--json"},
                                     log)),
                0);
      std::ifstream in(log);
      const nlohmann::json j = nlohmann::json::parse(in);
      EXPECT_EQ(j.at("policy"), "marl");
      EXPECT_EQ(j.at("comm"), comm);
      EXPECT_EQ(j.at("power"), power);
      EXPECT_EQ(j.at("episodes"), 3);
      for (const char* key : {"coverage_mean", "coverage_std", "discounted_reward_mean", "efficiency_mean"}) {
        EXPECT_TRUE(j.contains(key)) << key;
      }
      EXPECT_GE(j.at("coverage_mean").get<double>(), 0.0);
      EXPECT_LE(j.at("efficiency_mean").get<double>(), 1.0);
      EXPECT_EQ(j.at("actions"), "sampled");
    }
  }
  // Deterministic execution: reported, and other episodes than sampling's.
  const std::string sampled = dir + "/sampled.json", argmax = dir + "/argmax.json";
  ASSERT_EQ(wait_exit(spawn_isac({"eval", "--config", config, "--policy", dir + "/checkpoint.pt", "--episodes", "3",
                                  "--seed", "9", "--json"},
                                 sampled)),
            0);
  ASSERT_EQ(wait_exit(spawn_isac({"eval", "--config", config, "--policy", dir + "/checkpoint.pt", "--actions", "argmax",
                                  "--episodes", "3", "--seed", "9", "--json"},
                                 argmax)),
            0);
  std::ifstream sampled_in(sampled), argmax_in(argmax);
  const nlohmann::json js = nlohmann::json::parse(sampled_in), ja = nlohmann::json::parse(argmax_in);
  EXPECT_EQ(ja.at("actions"), "argmax");
  EXPECT_NE(ja.at("discounted_reward_mean"), js.at("discounted_reward_mean"));
  EXPECT_NE(wait_exit(spawn_isac({"eval", "--config", config, "--policy", "lawnmower", "--actions", "argmax"},
                                 dir + "/refused.txt")),
            0);
  EXPECT_NE(wait_exit(spawn_isac({"eval", "--config", config, "--policy", dir + "/checkpoint.pt", "--actions", "best"},
                                 dir + "/refused.txt")),
            0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace isac::train
