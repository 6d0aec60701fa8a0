// scripts/compare-policies: the paired differences it prints are those of the per-episode
// results of `isac eval` on the same seed, with the standard error of the differences; a
// recipe of several checkpoints is averaged per episode; bad input names what is wrong.
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

namespace {

struct CommandRun {
  int exit_code = -1;
  std::string out;
};

// Runs `command`, its stdout (and stderr unless `stdout_only`) in out.
CommandRun run(const std::string& command, bool stdout_only = false) {
  CommandRun r;
  FILE* p = popen((command + (stdout_only ? " 2>/dev/null" : " 2>&1")).c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

const std::string kConfig = std::string(ISAC_CONFIG_DIR) + "/paper.json";

std::string compare(const std::string& args) {
  return std::string("/usr/bin/python3 ") + ISAC_SOURCE_DIR + "/scripts/compare-policies --isac " + ISAC_BIN +
         " --config " + kConfig + " " + args;
}

std::vector<double> eval_coverage(const std::string& policy) {
  const CommandRun r = run(
      std::string(ISAC_BIN) + " eval --policy " + policy + " --config " + kConfig + " --episodes 6 --seed 41 --json",
      true);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  std::vector<double> out;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  for (const auto& e : doc.at("per_episode")) out.push_back(e.at("coverage").get<double>());
  return out;
}

TEST(ComparePolicies, PairedDifferencesAreThoseOfTheSameEpisodes) {
  const std::string json_path = ::testing::TempDir() + "/compare.json";
  const CommandRun r = run(compare("--episodes 6 --seed 41 --baseline mower --json " + json_path +
                                   " mower=lawnmower rnd=random both=random+greedy"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("| rnd | "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| both/2 | "), std::string::npos) << r.out;
  nlohmann::json doc;
  std::ifstream(json_path) >> doc;
  const std::vector<double> mower = eval_coverage("lawnmower"), rnd = eval_coverage("random"),
                            greedy = eval_coverage("greedy");
  std::vector<double> diff, pooled_diff;
  for (size_t e = 0; e < mower.size(); ++e) {
    diff.push_back(rnd[e] - mower[e]);
    pooled_diff.push_back((rnd[e] + greedy[e]) / 2 - mower[e]);
  }
  const auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  const auto stderr_of = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / (v.size() - 1) / v.size());
  };
  const nlohmann::json& rows = doc["rows"];
  ASSERT_EQ(rows.size(), 5u);  // mower, rnd, both/1, both/2, both
  EXPECT_EQ(rows[1]["policy"], "rnd");
  EXPECT_NEAR(rows[1]["coverage"]["mean"].get<double>(), mean(rnd), 1e-12);
  EXPECT_NEAR(rows[1]["coverage"]["diff"].get<double>(), mean(diff), 1e-12);
  EXPECT_NEAR(rows[1]["coverage"]["diff_stderr"].get<double>(), stderr_of(diff), 1e-12);
  EXPECT_EQ(rows[4]["training_seeds"], 2);
  EXPECT_NEAR(rows[4]["coverage"]["diff"].get<double>(), mean(pooled_diff), 1e-12);
  EXPECT_EQ(rows[0]["coverage"]["diff"].get<double>(), 0.0);
}

TEST(ComparePolicies, BadInputIsNamed) {
  CommandRun r = run(compare("--episodes 6 --seed 1 --baseline nobody a=random"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--baseline 'nobody': expected one of the labels a"), std::string::npos) << r.out;
  r = run(compare("--episodes 1 --seed 1 --baseline a a=random"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--episodes = 1: expected at least 2"), std::string::npos) << r.out;
  r = run(compare("--episodes 3 --seed 1 --baseline a a=random,speed=fast"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("option 'speed=fast'"), std::string::npos) << r.out;
}

}  // namespace
