// The isac subcommands. Each takes the argument vector after its own name and returns the
// process exit code; UsageError and ConfigError are reported by main.
#pragma once

#include <string>

namespace isac::cli {

// Path of the shipped default scenario.
std::string default_config_path();

// isac snapshot --input FILE [--config FILE]
int run_snapshot(int argc, char** argv, int first);
// isac eval --config FILE --policy NAME --episodes N --seed S [--json]
int run_eval(int argc, char** argv, int first);
// isac bench sim [--envs N] [--uavs M] [--targets q] [--steps S] [--json] [--config FILE]
int run_bench(int argc, char** argv, int first);

}  // namespace isac::cli
