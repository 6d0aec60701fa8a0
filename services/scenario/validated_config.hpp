// ValidatedConfig: the one config load of every program (isac and its subcommands, isac-twin,
// isac-agent --config, the benchmarks, the Python package). It reads the scenario
// (sim::load_config), validates the sections other modules own (policy, train) the way those
// modules do, and refuses up front a scenario whose world arrays would not fit in memory for
// one environment. Every error is a sim::ConfigError naming the file and the dotted field:
//   "config/x.json: train.learning_rate = -1: expected a number in [1e-08, 1]".
// This module may know every section; services/cli (the option parser below every program)
// knows none of them.
#pragma once

#include <string>

#include "services/sim/config.hpp"

namespace isac::scenario {

// Loads `path` and validates all of it (see above); throws sim::ConfigError.
sim::Config load_validated_config(const std::string& path);

// Validates the policy and train sections and the memory of one environment of an already
// parsed config; errors prefixed with "<origin>: " (a file name, or where the config came from).
void validate_whole_config(const sim::Config& config, const std::string& origin);

}  // namespace isac::scenario
