// GET /api/v1/checkpoints' listing (twin::TwinPolicy::checkpoints) does not follow links out of
// the models and data folders: a link to /etc/passwd named x.pt, or to a folder outside, is not
// listed (neither its size nor its SHA-256); files and links inside the folders are.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "services/api/run_history.hpp"
#include "services/twin/twin_api.hpp"
#include "services/twin/twin_policy.hpp"

namespace {

namespace fs = std::filesystem;

TEST(CheckpointListing, LinksOutOfTheAllowedFoldersAreNotListed) {
  const fs::path root = fs::path(::testing::TempDir()) / ("checkpoint_listing_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "models");
  fs::create_directories(root / "data" / "jobs" / "3" / "run");
  fs::create_directories(root / "outside");
  std::ofstream(root / "models" / "a.pt") << "weights a";
  std::ofstream(root / "data" / "jobs" / "3" / "run" / "checkpoint.pt") << "weights 3";
  std::ofstream(root / "outside" / "secret.pt") << "secret";
  fs::create_symlink("/etc/passwd", root / "models" / "passwd.pt");
  fs::create_symlink(root / "outside" / "secret.pt", root / "data" / "secret.pt");
  fs::create_symlink(root / "outside", root / "models" / "outside_dir");
  fs::create_symlink(root / "models" / "a.pt", root / "data" / "inside_link.pt");

  isac::api::MemoryRunHistory history;
  isac::twin::TwinApi api(history, "test");
  isac::twin::TwinPolicyOptions o;
  o.models_dir = root / "models";
  o.data_dir = root / "data";
  isac::twin::TwinPolicy policy(api, o);
  std::set<std::string> ids, paths;
  for (const isac::api::CheckpointInfo& c : policy.checkpoints()) {
    ids.insert(c.id);
    paths.insert(c.path);
  }
  EXPECT_TRUE(ids.count("models/a.pt"));
  EXPECT_TRUE(ids.count("jobs/3"));
  for (const std::string& p : paths) {
    EXPECT_EQ(p.find("passwd"), std::string::npos) << p;
    EXPECT_EQ(p.find("outside"), std::string::npos) << p;
  }
  // The inside link resolves to models/a.pt (listed under its real place).
  EXPECT_EQ(ids.size(), paths.size());
  fs::remove_all(root);
}

}  // namespace
