// Overrides: the one config load of the Python package. A scenario file (or a JSON document)
// with dotted-key overrides ("uav.count": 8, "targets.models[0].share": 0.5) merged into the
// document before it is validated exactly as `isac` validates a file (scenario::validate_whole_config),
// so a bad key or value fails with the message `isac` prints for that file.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/sim/config.hpp"

namespace isac::python {

// A dotted config key and its value.
using Override = std::pair<std::string, nlohmann::json>;

// Sets `key` (dotted, with [i] for list entries) of `document` to `value`, creating objects on
// the way; throws sim::ConfigError naming the key when a part is not an object or list index.
void apply_override(nlohmann::json& document, const std::string& key, const nlohmann::json& value);

// The document with `overrides` applied in order; errors prefixed with "<origin>: ".
nlohmann::json merge_overrides(nlohmann::json document, const std::string& origin,
                               const std::vector<Override>& overrides);

// Loads the scenario at `path`, applies `overrides` in order and validates the whole config;
// errors are sim::ConfigError prefixed with "<path>: ", as `isac --config <path>` prints them.
sim::Config load_config_with_overrides(const std::string& path, const std::vector<Override>& overrides);

// The same for a document given in memory; `origin` prefixes the errors.
sim::Config parse_config_with_overrides(nlohmann::json document, const std::string& origin,
                                        const std::vector<Override>& overrides);

}  // namespace isac::python
