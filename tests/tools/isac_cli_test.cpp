// Runs the real `isac` binary and checks what a user's script would rely on.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/mount.h>
#include <sys/wait.h>

namespace {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr together
};

CliRun run(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string(ISAC_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

const char* kGeometry = R"({
  "base_stations": [{"x": 0, "y": 0, "z": 25}],
  "targets": [{"x": 300, "y": 0, "z": 25, "rcs_dbsm": -12.8}],
  "uavs": [{"x": 400, "y": 0, "z": 25, "tx_power_dbm": 20}, {"x": 400, "y": 100, "z": 25, "tx_power_dbm": 20}]
})";

TEST(IsacCli, SnapshotPrintsTheDocumentedJson) {
  const CliRun r = run("snapshot --input " + write_temp("geo.json", kGeometry));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["sensing"].size(), 2u);
  EXPECT_NEAR(j["sensing"][0]["snr_db"].get<double>(), -7.73, 0.01);
  EXPECT_EQ(j["links"].size(), 2u);
  EXPECT_EQ(j["links"][0]["status"], "decoded");
  EXPECT_DOUBLE_EQ(j["coverage"].get<double>(), 1.0);
  EXPECT_TRUE(j.contains("reward"));
}

TEST(IsacCli, SnapshotRejectsBadInput) {
  CliRun r = run("snapshot --input " + write_temp("bad.json", "{\"targets\": ["));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("malformed JSON"), std::string::npos) << r.out;
  r = run("snapshot --input " + write_temp("empty.json", R"({"base_stations": [], "targets": [], "uavs": []})"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("base_stations: expected 1 to"), std::string::npos) << r.out;
  r = run("snapshot --input /nonexistent.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("cannot open"), std::string::npos) << r.out;
  r = run("snapshot");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--input is required"), std::string::npos) << r.out;
}

TEST(IsacCli, EvalJsonHasTheSummaryKeys) {
  const CliRun r = run("eval --policy lawnmower --episodes 2 --seed 3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"policy", "episodes", "coverage_mean", "coverage_std", "discounted_reward_mean", "efficiency_mean"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["episodes"], 2);
  EXPECT_GE(j["coverage_mean"].get<double>(), 0);
  EXPECT_LE(j["coverage_mean"].get<double>(), 1);
  EXPECT_LE(j["efficiency_mean"].get<double>(), 1);
  // Same seed, same numbers.
  EXPECT_EQ(run("eval --policy lawnmower --episodes 2 --seed 3 --json").out, r.out);
}

TEST(IsacCli, EvalRejectsBadOptions) {
  CliRun r = run("eval --policy lawnmower --episodes 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--episodes"), std::string::npos) << r.out;
  r = run("eval --policy lawnmower --frobnicate 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("unknown option --frobnicate"), std::string::npos) << r.out;
}

TEST(IsacCli, ConfigErrorsNameTheKey) {
  std::ifstream in(std::string(ISAC_CONFIG_DIR) + "/paper.json");
  auto doc = nlohmann::json::parse(in);
  doc["uav"]["q_max"] = -4;
  const CliRun r = run("eval --policy random --episodes 1 --config " + write_temp("cfg.json", doc.dump()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("uav.q_max = -4 is out of range [1, 1000]"), std::string::npos) << r.out;
}

TEST(IsacCli, BenchSimJson) {
  const CliRun r = run("bench sim --envs 2 --uavs 3 --targets 10 --steps 50 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["env_steps_per_s"].get<double>(), 0);
  EXPECT_EQ(j["env_steps"], 100);
  EXPECT_EQ(j["uavs"], 3);
  EXPECT_EQ(j["targets"], 10);
}

}  // namespace

#ifdef ISAC_TEST_WITH_TORCH
// `isac train` on a full disk (a 1 MiB tmpfs this test mounts and fills; root only, skipped
// otherwise) exits 1 naming the checkpoint file, and leaves no checkpoint.pt.tmp behind.
TEST(IsacCli, TrainOnAFullDiskExits1NamingTheFileAndLeavesNoTmp) {
  const std::string dir = ::testing::TempDir() + "/full-disk-" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  if (::geteuid() != 0 || ::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=1m") != 0) {
    std::filesystem::remove_all(dir);
    GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  }
  {
    std::ofstream filler(dir + "/filler", std::ios::binary);
    const std::string block(4096, 'x');
    while (filler.write(block.data(), static_cast<std::streamsize>(block.size())) && filler.flush()) {
    }
  }
  nlohmann::json config;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> config;
  config["episode"]["max_steps"] = 10;
  const CliRun r =
      run("train --config " + write_temp("full-disk.json", config.dump()) + " --out " + dir + "/run --epochs 1");
  const bool tmp_left = std::filesystem::exists(dir + "/run/checkpoint.pt.tmp");
  ::umount2(dir.c_str(), MNT_DETACH);
  std::filesystem::remove_all(dir);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find(dir + "/run/checkpoint.pt: cannot write the checkpoint"), std::string::npos) << r.out;
  EXPECT_FALSE(tmp_left);
}
#endif
