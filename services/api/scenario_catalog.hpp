// ScenarioCatalog: the scenarios a client may choose (GET /api/v1/scenarios): every config
// file `*.json` in the config folder the twin finds (services/cli/config_path.hpp, or a
// folder given), by name, with its document validated as a config file is. A file that does
// not validate is listed with its error and no document, so a client sees why it is missing.
// No httplib here.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace isac::api {

// The catalog of `dir` ("" = cli::config_dir()): {"dir", "scenarios": [{"name", "file",
// "config" (or null), "error" (or null)}]}, sorted by name.
nlohmann::json scenario_catalog(const std::string& dir = "");

}  // namespace isac::api
