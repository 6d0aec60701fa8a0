// Data-parallel training (`isac train --world-size N --rank R --master HOST:PORT`), run as real
// processes: the options and their environment defaults; one rank equal to a plain run bit for
// bit; 2 ranks with half the batch each equal to one process with the whole batch (within a
// float tolerance, also with batch-wide advantage standardisation and an uneven split); a
// killed rank ending the other with a clear error; --resume of a 2-rank run; scripts/train-
// distributed (N ranks, the first failure, SIGTERM forwarded); and 2 ranks in two network
// namespaces the test makes (root only, else skipped).
#include "services/train/distributed.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/wait.h>

#include "services/train/trainer.hpp"
#include "tests/policy/policy_test_util.hpp"

namespace isac::train {
namespace {

namespace fs = std::filesystem;
using policy::testing::toy_document;

// Largest |a_i - b_i| between two runs' parameters after 4 updates that we accept as the same
// run: float sums in another order (the halves' gradients added by the all-reduce) amplified by
// RMSProp's division by the gradients' running RMS. Observed: 3.0e-8 (even split) and 4.1e-8
// (uneven, standardised); both ranks seeding the same episodes instead gave 0.04.
constexpr float kParameterTolerance = 1e-6f;

// resolve_dist_options with the environment `env`.
DistOptions resolve(const std::optional<std::string>& world_size, const std::optional<std::string>& rank,
                    const std::optional<std::string>& master, const std::map<std::string, std::string>& env = {},
                    const std::optional<std::string>& timeout_s = std::nullopt) {
  return resolve_dist_options(world_size, rank, master, timeout_s, [&](const char* name) -> const char* {
    const auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
}

// The message of what resolve throws ("" when it throws nothing).
std::string resolve_error(const std::optional<std::string>& world_size, const std::optional<std::string>& rank,
                          const std::optional<std::string>& master, const std::map<std::string, std::string>& env = {},
                          const std::optional<std::string>& timeout_s = std::nullopt) {
  try {
    resolve(world_size, rank, master, env, timeout_s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DistOptions, CommandLineOverEnvironmentOverDefaults) {
  const DistOptions plain = resolve(std::nullopt, std::nullopt, std::nullopt);
  EXPECT_EQ(plain.world_size, 1);
  EXPECT_EQ(plain.rank, 0);
  const std::map<std::string, std::string> env{
      {"WORLD_SIZE", "4"}, {"RANK", "3"}, {"MASTER_ADDR", "10.0.0.7"}, {"MASTER_PORT", "29511"}};
  const DistOptions from_env = resolve(std::nullopt, std::nullopt, std::nullopt, env);
  EXPECT_EQ(from_env.world_size, 4);
  EXPECT_EQ(from_env.rank, 3);
  EXPECT_EQ(from_env.master_host, "10.0.0.7");
  EXPECT_EQ(from_env.master_port, 29511);
  const DistOptions given = resolve("2", "1", "host-a:1234", env, "7.5");
  EXPECT_EQ(given.world_size, 2);
  EXPECT_EQ(given.rank, 1);
  EXPECT_EQ(given.master_host, "host-a");
  EXPECT_EQ(given.master_port, 1234);
  EXPECT_EQ(given.timeout_s, 7.5);
}

TEST(DistOptions, ErrorsNameTheOptionOrVariableAndTheRange) {
  EXPECT_EQ(resolve_error("2", "2", "h:1"), "--rank = \"2\": expected a rank in [0, 1] (world size 2)");
  EXPECT_EQ(resolve_error("0", std::nullopt, std::nullopt), "--world-size = \"0\": expected an integer in [1, 1024]");
  EXPECT_EQ(resolve_error("two", std::nullopt, std::nullopt),
            "--world-size = \"two\": expected an integer in [1, 1024]");
  EXPECT_EQ(resolve_error(std::nullopt, std::nullopt, std::nullopt, {{"WORLD_SIZE", "3"}, {"RANK", "-1"}}),
            "RANK = \"-1\": expected an integer in [0, 1023]");
  EXPECT_EQ(resolve_error("2", "0", "h:70000"), "--master port = \"70000\": expected an integer in [1, 65535]");
  EXPECT_EQ(resolve_error("2", "0", "h"), "--master = \"h\": expected HOST:PORT");
  EXPECT_EQ(resolve_error("2", "0", std::nullopt, {{"MASTER_ADDR", "h"}, {"MASTER_PORT", "0"}}),
            "MASTER_PORT = \"0\": expected an integer in [1, 65535]");
  EXPECT_EQ(resolve_error("2", "0", std::nullopt),
            "--world-size 2 needs --master HOST:PORT (or MASTER_ADDR and MASTER_PORT)");
  EXPECT_EQ(resolve_error("2", "0", "h:1", {}, "0"),
            "--dist-timeout-s = \"0\": expected a number of seconds in (0, 86400]");
}

// A TCP port on 127.0.0.1 that was free a moment ago.
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof a;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &length) == 0;
  ::close(fd);
  return ok ? ntohs(a.sin_port) : 29500;
}

// Runs `argv` (argv[0] a path) with its output in `log`; its pid.
pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  return pid;
}

// The exit status of `pid` (-1 when it died by a signal).
int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Whole text of a file ("" when absent).
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// `isac train` with `args` plus the rank's options; argv.
std::vector<std::string> train_argv(std::vector<std::string> args, int world_size, int rank,
                                    const std::string& master) {
  std::vector<std::string> argv{ISAC_BINARY, "train"};
  argv.insert(argv.end(), args.begin(), args.end());
  if (world_size > 0) {
    for (const std::string& a : {std::string("--world-size"), std::to_string(world_size), std::string("--rank"),
                                 std::to_string(rank), std::string("--master"), master}) {
      argv.push_back(a);
    }
  }
  return argv;
}

// A scratch folder of one test, emptied.
struct Scratch {
  explicit Scratch(const std::string& name) : dir(::testing::TempDir() + "/" + name) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
  // Writes `document` as a config file; its path.
  std::string config(const nlohmann::json& document, const std::string& name = "toy.json") const {
    std::ofstream(dir + "/" + name) << document.dump();
    return dir + "/" + name;
  }
  std::string dir;
};

// Runs `world_size` ranks of `isac train args` on 127.0.0.1 (rank r > 0 given --out
// out + ".rank<r>" so that writing there would show); rank 0's and the others' exit statuses
// (world_size 0: a plain run without the options).
std::vector<int> run_ranks(const std::vector<std::string>& args, const std::string& out, int world_size,
                           const std::string& logs) {
  const std::string master = "127.0.0.1:" + std::to_string(free_port());
  std::vector<pid_t> pids;
  for (int r = 0; r < std::max(1, world_size); ++r) {
    std::vector<std::string> a = args;
    a.push_back("--out");
    a.push_back(r == 0 ? out : out + ".rank" + std::to_string(r));
    pids.push_back(spawn(train_argv(a, world_size, r, master), logs + ".rank" + std::to_string(r) + ".log"));
  }
  std::vector<int> codes;
  for (const pid_t p : pids) codes.push_back(wait_exit(p));
  return codes;
}

// The parameters of a run folder's checkpoint.
std::vector<float> parameters_of(const std::string& out) {
  return Trainer::resume(checkpoint_path(out))->flat_parameters();
}

// Largest element-wise |a - b| (infinity when the sizes differ).
double max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return INFINITY;
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, static_cast<double>(std::fabs(a[i] - b[i])));
  return d;
}

// The coverage column of a run's log.jsonl.
std::vector<double> logged_coverage(const std::string& out) {
  std::vector<double> coverage;
  std::ifstream in(out + "/log.jsonl");
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) coverage.push_back(nlohmann::json::parse(line).at("coverage").get<double>());
  }
  return coverage;
}

TEST(DistributedTrain, OneRankIsThePlainRunBitForBit) {
  const Scratch s("isac_dist_one_rank");
  const std::vector<std::string> args{"--config", s.config(toy_document()), "--epochs", "2", "--seed", "3"};
  ASSERT_EQ(run_ranks(args, s.dir + "/plain", 0, s.dir + "/plain"), std::vector<int>{0});
  ASSERT_EQ(run_ranks(args, s.dir + "/one", 1, s.dir + "/one"), std::vector<int>{0});
  EXPECT_EQ(parameters_of(s.dir + "/one"), parameters_of(s.dir + "/plain"));
  EXPECT_EQ(logged_coverage(s.dir + "/one"), logged_coverage(s.dir + "/plain"));
}

// A key of the last line of a run's log.jsonl.
double last_logged(const std::string& out, const std::string& key) {
  std::ifstream in(out + "/log.jsonl");
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return nlohmann::json::parse(last).at(key).get<double>();
}

// Trains `document` for 2 epochs (4 updates of the toy's batch) in one process and in 2 ranks,
// and compares the parameters and the logged coverage.
void expect_two_ranks_equal_one_process(const nlohmann::json& document, const std::string& name) {
  const Scratch s(name);
  const std::vector<std::string> args{"--config", s.config(document), "--epochs", "2", "--seed", "11"};
  ASSERT_EQ(run_ranks(args, s.dir + "/one", 0, s.dir + "/one"), std::vector<int>{0});
  ASSERT_EQ(run_ranks(args, s.dir + "/two", 2, s.dir + "/two"), (std::vector<int>{0, 0}))
      << read_text(s.dir + "/two.rank0.log") << read_text(s.dir + "/two.rank1.log");
  EXPECT_FALSE(fs::exists(s.dir + "/two.rank1")) << "rank 1 wrote into its --out";
  const std::vector<float> one = parameters_of(s.dir + "/one"), two = parameters_of(s.dir + "/two");
  const double difference = max_abs_difference(one, two);
  std::printf("[ %s ] %zu parameters, max |one process - 2 ranks| = %.3g (tolerance %.0e)\n", name.c_str(), one.size(),
              difference, static_cast<double>(kParameterTolerance));
  EXPECT_LE(difference, kParameterTolerance);
  EXPECT_NE(one, parameters_of(s.dir + "/two")) << "cannot tell: the runs did not train";
  // The same episodes, seen whole in rank 0's log.
  const std::vector<double> c1 = logged_coverage(s.dir + "/one"), c2 = logged_coverage(s.dir + "/two");
  ASSERT_EQ(c1.size(), 2u);
  ASSERT_EQ(c2.size(), 2u);
  for (size_t e = 0; e < c1.size(); ++e) EXPECT_NEAR(c1[e], c2[e], 1e-9) << "epoch " << e + 1;
  EXPECT_EQ(last_logged(s.dir + "/two", "episodes"), document["train"]["episodes_per_epoch"].get<double>());
  EXPECT_EQ(last_logged(s.dir + "/two", "env_steps"), last_logged(s.dir + "/one", "env_steps"));
  EXPECT_NEAR(last_logged(s.dir + "/two", "value_loss"), last_logged(s.dir + "/one", "value_loss"),
              1e-5 * std::fabs(last_logged(s.dir + "/one", "value_loss")));
  // The all-reduce time is logged per epoch (0 in one process).
  EXPECT_GT(last_logged(s.dir + "/two", "allreduce_ms"), 0.0);
  EXPECT_EQ(last_logged(s.dir + "/one", "allreduce_ms"), 0.0);
}

TEST(DistributedTrain, TwoRanksWithHalfTheBatchEqualOneProcessWithTheWholeBatch) {
  expect_two_ranks_equal_one_process(toy_document(), "isac_dist_equal");
}

TEST(DistributedTrain, TwoRanksEqualOneProcessWithBatchWideStandardisationAndAnUnevenSplit) {
  nlohmann::json d = toy_document();
  d["train"]["batch_episodes"] = 3;  // rank 0 plays 1 episode, rank 1 plays 2
  d["train"]["episodes_per_epoch"] = 6;
  d["train"]["normalize_advantage"] = true;
  d["train"]["grad_clip_norm"] = 0.5;
  expect_two_ranks_equal_one_process(d, "isac_dist_equal_uneven");
}

TEST(DistributedTrain, ResumeOfATwoRankRunEqualsTheUninterruptedRun) {
  const Scratch s("isac_dist_resume");
  const std::string config = s.config(toy_document());
  ASSERT_EQ(run_ranks({"--config", config, "--epochs", "2", "--seed", "5"}, s.dir + "/straight", 2, s.dir + "/a"),
            (std::vector<int>{0, 0}));
  ASSERT_EQ(run_ranks({"--config", config, "--epochs", "1", "--seed", "5"}, s.dir + "/split", 2, s.dir + "/b"),
            (std::vector<int>{0, 0}));
  ASSERT_EQ(Trainer::resume(checkpoint_path(s.dir + "/split"))->epoch(), 1);
  // Every rank is given --resume; only rank 0 has the folder (rank 1's is ".rank1", absent).
  const std::string master = "127.0.0.1:" + std::to_string(free_port());
  const pid_t r0 = spawn(train_argv({"--resume", s.dir + "/split", "--epochs", "2"}, 2, 0, master), s.dir + "/c0.log");
  const pid_t r1 =
      spawn(train_argv({"--resume", s.dir + "/split.rank1", "--epochs", "2"}, 2, 1, master), s.dir + "/c1.log");
  ASSERT_EQ(wait_exit(r0), 0) << read_text(s.dir + "/c0.log");
  ASSERT_EQ(wait_exit(r1), 0) << read_text(s.dir + "/c1.log");
  EXPECT_FALSE(fs::exists(s.dir + "/split.rank1"));
  EXPECT_EQ(Trainer::resume(checkpoint_path(s.dir + "/split"))->epoch(), 2);
  EXPECT_EQ(parameters_of(s.dir + "/split"), parameters_of(s.dir + "/straight"));
  EXPECT_EQ(logged_coverage(s.dir + "/split"), logged_coverage(s.dir + "/straight"));
}

// Whether `pid` ended within `limit`; its exit status in `code` (-1: a signal).
bool ends_within(pid_t pid, std::chrono::seconds limit, int& code) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// Kills rank `victim` of a running 2-rank run once rank 0 has logged an epoch; the survivor
// must end with an error naming the failed collective (within its finite timeout).
void expect_a_killed_rank_ends_the_other(int victim, const std::string& name) {
  const Scratch s(name);
  nlohmann::json d = toy_document();
  d["train"]["episodes_per_epoch"] = 24;
  const std::string config = s.config(d), master = "127.0.0.1:" + std::to_string(free_port());
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r) {
    pids.push_back(
        spawn(train_argv({"--config", config, "--out", s.dir + "/run", "--epochs", "100000", "--dist-timeout-s", "20"},
                         2, r, master),
              s.dir + "/rank" + std::to_string(r) + ".log"));
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (logged_coverage(s.dir + "/run").empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(logged_coverage(s.dir + "/run").empty()) << read_text(s.dir + "/rank0.log");
  ASSERT_EQ(kill(pids[victim], SIGKILL), 0);
  wait_exit(pids[victim]);
  const int survivor = 1 - victim;
  int code = 0;
  // The survivor's timeout is 20 s; a closed connection is usually seen at once.
  const bool ended = ends_within(pids[survivor], std::chrono::seconds(120), code);
  if (!ended) {
    kill(pids[survivor], SIGKILL);
    wait_exit(pids[survivor]);
  }
  ASSERT_TRUE(ended) << "rank " << survivor << " still runs after rank " << victim << " was killed";
  EXPECT_EQ(code, 1);
  const std::string log = read_text(s.dir + "/rank" + std::to_string(survivor) + ".log");
  EXPECT_NE(log.find("rank " + std::to_string(survivor) + " of 2: an all-reduce failed (another rank stopped"),
            std::string::npos)
      << log;
}

TEST(DistributedTrain, AStoppedRankEndsTheOthersAtTheTimeout) {
  const Scratch s("isac_dist_stop");
  nlohmann::json d = toy_document();
  d["train"]["episodes_per_epoch"] = 24;
  const std::string config = s.config(d), master = "127.0.0.1:" + std::to_string(free_port());
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r) {
    pids.push_back(spawn(train_argv({"--config", config, "--out", s.dir + "/run" + (r == 0 ? "" : ".rank1"), "--epochs",
                                     "100000", "--dist-timeout-s", "3"},
                                    2, r, master),
                         s.dir + "/rank" + std::to_string(r) + ".log"));
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (logged_coverage(s.dir + "/run").empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(logged_coverage(s.dir + "/run").empty()) << read_text(s.dir + "/rank0.log");
  // Rank 1 hangs (its connections stay open): only the timeout can end rank 0.
  ASSERT_EQ(kill(pids[1], SIGSTOP), 0);
  int code = 0;
  const bool ended = ends_within(pids[0], std::chrono::seconds(120), code);
  kill(pids[1], SIGKILL);
  wait_exit(pids[1]);
  if (!ended) {
    kill(pids[0], SIGKILL);
    wait_exit(pids[0]);
  }
  ASSERT_TRUE(ended) << "rank 0 still runs with rank 1 stopped";
  EXPECT_EQ(code, 1);
  const std::string log = read_text(s.dir + "/rank0.log");
  EXPECT_NE(log.find("rank 0 of 2: an all-reduce failed"), std::string::npos) << log;
  EXPECT_NE(log.find("nothing came within --dist-timeout-s 3)"), std::string::npos) << log;
}

TEST(DistributedTrain, AKilledRankEndsTheOthersWithAClearError) {
  expect_a_killed_rank_ends_the_other(1, "isac_dist_kill1");
  expect_a_killed_rank_ends_the_other(0, "isac_dist_kill0");
}

TEST(DistributedTrain, RankZeroRefusingTheRunEndsTheOthersWithItsReason) {
  const Scratch s("isac_dist_refuse");
  const std::string config = s.config(toy_document());
  ASSERT_EQ(run_ranks({"--config", config, "--epochs", "1"}, s.dir + "/run", 0, s.dir + "/a"), std::vector<int>{0});
  // The folder holds a run: rank 0 refuses, and rank 1 says why.
  EXPECT_EQ(run_ranks({"--config", config, "--epochs", "1"}, s.dir + "/run", 2, s.dir + "/b"),
            (std::vector<int>{1, 1}));
  const std::string log = read_text(s.dir + "/b.rank1.log");
  EXPECT_NE(log.find("rank 1: rank 0 could not start the run: "), std::string::npos) << log;
  EXPECT_NE(log.find("already holds a run"), std::string::npos) << log;
}

TEST(DistributedTrain, BadOptionsAreUsageErrors) {
  const Scratch s("isac_dist_usage");
  const std::string config = s.config(toy_document());
  const pid_t p =
      spawn(train_argv({"--config", config, "--out", s.dir + "/run"}, 2, 2, "127.0.0.1:1"), s.dir + "/a.log");
  EXPECT_EQ(wait_exit(p), 2);
  EXPECT_NE(read_text(s.dir + "/a.log").find("--rank = \"2\": expected a rank in [0, 1]"), std::string::npos)
      << read_text(s.dir + "/a.log");
  EXPECT_FALSE(fs::exists(s.dir + "/run"));
}

// `scripts/train-distributed N args...` with this build's isac; argv.
std::vector<std::string> launcher_argv(int n, const std::vector<std::string>& args) {
  std::vector<std::string> argv{"/usr/bin/env", std::string("ISAC=") + ISAC_BINARY, "bash",
                                std::string(ISAC_DOCS_DIR) + "/../scripts/train-distributed", std::to_string(n)};
  argv.insert(argv.end(), args.begin(), args.end());
  return argv;
}

// Whether another process holds the run lock of `out` (rank 0 alive).
bool run_lock_held(const std::string& out) {
  const int fd = ::open((out + "/.lock").c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return held;
}

TEST(TrainDistributedScript, StartsNRanksAndExitsWithTheFirstFailure) {
  const Scratch s("isac_dist_script");
  const std::string config = s.config(toy_document());
  const std::vector<std::string> args{"--config", config, "--out", s.dir + "/run", "--epochs", "2", "--seed", "11"};
  ASSERT_EQ(wait_exit(spawn(launcher_argv(2, args), s.dir + "/a.log")), 0) << read_text(s.dir + "/a.log");
  ASSERT_EQ(run_ranks({"--config", config, "--epochs", "2", "--seed", "11"}, s.dir + "/one", 0, s.dir + "/one"),
            std::vector<int>{0});
  EXPECT_LE(max_abs_difference(parameters_of(s.dir + "/run"), parameters_of(s.dir + "/one")), kParameterTolerance);
  // The folder now holds a run: rank 0 refuses (exit 1), and so does the launcher.
  EXPECT_EQ(wait_exit(spawn(launcher_argv(2, args), s.dir + "/b.log")), 1);
  EXPECT_NE(read_text(s.dir + "/b.log").find("already holds a run"), std::string::npos) << read_text(s.dir + "/b.log");
  EXPECT_EQ(wait_exit(spawn(launcher_argv(0, args), s.dir + "/c.log")), 2);
}

TEST(TrainDistributedScript, ForwardsSigtermToEveryRank) {
  const Scratch s("isac_dist_script_term");
  nlohmann::json d = toy_document();
  d["train"]["episodes_per_epoch"] = 24;
  const std::string out = s.dir + "/run";
  const pid_t launcher =
      spawn(launcher_argv(2, {"--config", s.config(d), "--out", out, "--epochs", "100000"}), s.dir + "/a.log");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (logged_coverage(out).empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(logged_coverage(out).empty()) << read_text(s.dir + "/a.log");
  ASSERT_TRUE(run_lock_held(out));
  ASSERT_EQ(kill(launcher, SIGTERM), 0);
  int code = 0;
  const bool ended = ends_within(launcher, std::chrono::seconds(120), code);
  if (!ended) kill(launcher, SIGKILL);
  ASSERT_TRUE(ended) << "the launcher still runs after SIGTERM";
  EXPECT_EQ(code, 128 + SIGTERM) << read_text(s.dir + "/a.log");  // the first rank's status: killed by SIGTERM
  EXPECT_FALSE(run_lock_held(out)) << "rank 0 still runs";
}

// Runs a shell command quietly; its exit status.
int sh(const std::string& command) { return std::system((command + " >/dev/null 2>&1").c_str()); }

// Two network namespaces joined by a veth pair (10.79.<n>.1 and .2), deleted at destruction.
class TwoHosts {
 public:
  TwoHosts() : prefix_("isacdp" + std::to_string(::getpid() % 100000)) {
    subnet_ = "10.79." + std::to_string(::getpid() % 250 + 1) + ".";
    ok_ = sh("ip netns add " + ns(1)) == 0 && sh("ip netns add " + ns(2)) == 0 &&
          sh("ip link add " + prefix_ + "a type veth peer name " + prefix_ + "b") == 0 &&
          sh("ip link set " + prefix_ + "a netns " + ns(1)) == 0 &&
          sh("ip link set " + prefix_ + "b netns " + ns(2)) == 0;
    for (int h = 1; ok_ && h <= 2; ++h) {
      const std::string dev = prefix_ + (h == 1 ? "a" : "b");
      ok_ = in(h, "ip link set lo up") == 0 && in(h, "ip addr add " + address(h) + "/24 dev " + dev) == 0 &&
            in(h, "ip link set " + dev + " up") == 0;
    }
  }
  ~TwoHosts() {
    sh("ip netns delete " + ns(1));
    sh("ip netns delete " + ns(2));
  }
  TwoHosts(const TwoHosts&) = delete;
  TwoHosts& operator=(const TwoHosts&) = delete;
  // Whether both namespaces and the link were made.
  bool ok() const { return ok_; }
  // Host h's namespace and address.
  std::string ns(int h) const { return prefix_ + "-h" + std::to_string(h); }
  std::string address(int h) const { return subnet_ + std::to_string(h); }
  // Runs `command` in host h; its exit status.
  int in(int h, const std::string& command) const { return sh("ip netns exec " + ns(h) + " " + command); }

 private:
  std::string prefix_, subnet_;
  bool ok_ = false;
};

TEST(DistributedTrain, TwoRanksInTwoNetworkNamespacesTrain) {
  if (::geteuid() != 0 || sh("command -v ip") != 0) GTEST_SKIP() << "needs root and ip to make network namespaces";
  const TwoHosts hosts;
  ASSERT_TRUE(hosts.ok()) << "could not make the namespaces";
  const Scratch s("isac_dist_netns");
  const std::vector<std::string> args{"--config", s.config(toy_document()), "--epochs", "2", "--seed", "11"};
  ASSERT_EQ(run_ranks(args, s.dir + "/one", 0, s.dir + "/one"), std::vector<int>{0});
  const std::string master = hosts.address(1) + ":29500";
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r) {
    std::vector<std::string> a = args;
    a.insert(a.end(), {"--out", s.dir + "/two" + (r == 0 ? "" : ".rank1"), "--dist-timeout-s", "60"});
    std::vector<std::string> argv{"/usr/bin/env", "ip", "netns", "exec", hosts.ns(r + 1)};
    const std::vector<std::string> train = train_argv(a, 2, r, master);
    argv.insert(argv.end(), train.begin(), train.end());
    pids.push_back(spawn(argv, s.dir + "/ns.rank" + std::to_string(r) + ".log"));
  }
  ASSERT_EQ(wait_exit(pids[0]), 0) << read_text(s.dir + "/ns.rank0.log");
  ASSERT_EQ(wait_exit(pids[1]), 0) << read_text(s.dir + "/ns.rank1.log");
  EXPECT_EQ(logged_coverage(s.dir + "/two").size(), 2u);
  const double difference = max_abs_difference(parameters_of(s.dir + "/one"), parameters_of(s.dir + "/two"));
  std::printf("[ netns ] max |one process - 2 ranks across namespaces| = %.3g\n", difference);
  EXPECT_LE(difference, kParameterTolerance);
  EXPECT_GT(last_logged(s.dir + "/two", "allreduce_ms"), 0.0);
}

}  // namespace
}  // namespace isac::train
