// Helpers shared by the world-model tests: the shipped config and small variations of it.
#pragma once

#include <string>

#include "services/sim/config.hpp"

namespace isac::sim::testing {

// Path of the shipped paper scenario.
inline std::string paper_config_path() { return std::string(ISAC_CONFIG_DIR) + "/paper.json"; }

// The shipped paper scenario.
inline Config paper_config() { return load_config(paper_config_path()); }

// The message parse_config throws for `doc`, or "" when it is valid.
inline std::string config_error_of(const nlohmann::json& doc) {
  try {
    parse_config(doc);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace isac::sim::testing
