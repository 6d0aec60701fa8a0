#include "services/cli/config_path.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace isac::cli {

namespace fs = std::filesystem;

const char* const kDefaultConfigHelp =
    "--config defaults to paper.json in $ISAC_CONFIG_DIR, else in ./config, else in the nearest config/ above the "
    "executable (or share/isac/config there)";

namespace {

bool has_scenario(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "paper.json", ec);
}

}  // namespace

std::string config_dir() {
  if (const char* env = std::getenv("ISAC_CONFIG_DIR"); env && *env) return env;
  if (has_scenario("config")) return "config";
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "config";
  for (fs::path dir = exe.parent_path(); !dir.empty(); dir = dir.parent_path()) {
    if (has_scenario(dir / "config")) return (dir / "config").string();
    if (has_scenario(dir / "share" / "isac" / "config")) return (dir / "share" / "isac" / "config").string();
    if (dir == dir.root_path()) break;
  }
  return "config";
}

std::string default_config_path() { return config_dir() + "/paper.json"; }

}  // namespace isac::cli
