// services/cli/config_path.hpp's lookup order: $ISAC_CONFIG_DIR, then ./config (when it holds
// paper.json), then the nearest config/ above the executable (here: the checkout's config/,
// since this test runs from a build tree inside it). Each test runs in a fresh temporary
// working directory with ISAC_CONFIG_DIR unset and restores both afterwards.
#include "services/cli/config_path.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

// Each test in a fresh temporary working directory, ISAC_CONFIG_DIR unset; both restored after.
class ConfigPathTest : public ::testing::Test {
 protected:
  void SetUp() override {
    old_cwd_ = fs::current_path();
    if (const char* env = std::getenv("ISAC_CONFIG_DIR")) old_env_ = env;
    unsetenv("ISAC_CONFIG_DIR");
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    work_ =
        fs::path(::testing::TempDir()) / ("config_path_" + std::to_string(getpid()) + "_" + std::string(info->name()));
    fs::remove_all(work_);
    fs::create_directories(work_);
    fs::current_path(work_);
  }
  void TearDown() override {
    fs::current_path(old_cwd_);
    if (old_env_) {
      setenv("ISAC_CONFIG_DIR", old_env_->c_str(), 1);
    } else {
      unsetenv("ISAC_CONFIG_DIR");
    }
    fs::remove_all(work_);
  }
  // Makes `dir` (relative to the working directory) with a paper.json in it.
  static void make_scenario_dir(const fs::path& dir) {
    fs::create_directories(dir);
    std::ofstream(dir / "paper.json") << "{}";
  }

  fs::path old_cwd_, work_;
  std::optional<std::string> old_env_;
};

TEST_F(ConfigPathTest, EnvironmentVariableComesFirst) {
  make_scenario_dir("config");
  setenv("ISAC_CONFIG_DIR", "/somewhere/else", 1);
  EXPECT_EQ(isac::cli::config_dir(), "/somewhere/else");
  EXPECT_EQ(isac::cli::default_config_path(), "/somewhere/else/paper.json");
}

TEST_F(ConfigPathTest, EmptyEnvironmentVariableCountsAsUnset) {
  make_scenario_dir("config");
  setenv("ISAC_CONFIG_DIR", "", 1);
  EXPECT_EQ(isac::cli::config_dir(), "config");
}

TEST_F(ConfigPathTest, WorkingDirectoryConfigComesSecond) {
  make_scenario_dir("config");
  EXPECT_EQ(isac::cli::config_dir(), "config");
  EXPECT_EQ(isac::cli::default_config_path(), "config/paper.json");
}

TEST_F(ConfigPathTest, ConfigFolderWithoutPaperJsonIsSkipped) {
  fs::create_directories("config");
  std::ofstream("config/other.json") << "{}";
  const fs::path found = isac::cli::config_dir();
  EXPECT_NE(found, "config");
  EXPECT_TRUE(fs::equivalent(found, ISAC_CONFIG_DIR)) << found;
}

TEST_F(ConfigPathTest, ElseTheNearestConfigAboveTheExecutable) {
  const fs::path found = isac::cli::config_dir();
  EXPECT_TRUE(found.is_absolute()) << found;
  EXPECT_TRUE(fs::equivalent(found, ISAC_CONFIG_DIR)) << found;
  EXPECT_TRUE(fs::is_regular_file(isac::cli::default_config_path()));
}

}  // namespace
