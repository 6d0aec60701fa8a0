#include "services/api/scenario_catalog.hpp"

#include <algorithm>
#include <exception>
#include <filesystem>
#include <system_error>
#include <vector>

#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/config_params.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::api {

namespace fs = std::filesystem;

nlohmann::json scenario_catalog(const std::string& dir) {
  const std::string folder = dir.empty() ? cli::config_dir() : dir;
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".json" && it->is_regular_file(ec)) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  nlohmann::json scenarios = nlohmann::json::array();
  for (const fs::path& file : files) {
    nlohmann::json entry = {
        {"name", file.stem().string()}, {"file", file.filename().string()}, {"config", nullptr}, {"error", nullptr}};
    try {
      nlohmann::json document = sim::read_json_file(file.string());
      scenario::validate_whole_config(sim::parse_config(document), file.string());
      entry["config"] = std::move(document);
    } catch (const std::exception& e) {
      const std::string what = e.what();
      entry["error"] = what.find(file.string()) == std::string::npos ? file.string() + ": " + what : what;
    }
    scenarios.push_back(std::move(entry));
  }
  // The names each choice parameter takes (e.g. reward.mode), from the config's own table.
  nlohmann::json choices = nlohmann::json::object();
  for (const sim::ConfigParam& p : sim::config_params()) {
    if (p.kind == sim::ParamKind::kChoice) choices[p.key] = p.choices;
  }
  return {{"dir", folder}, {"scenarios", scenarios}, {"choices", choices}};
}

}  // namespace isac::api
