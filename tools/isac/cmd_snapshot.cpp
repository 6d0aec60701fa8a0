// isac snapshot: one frozen geometry in, its sensing and radio links out (JSON).
#include <fstream>
#include <iostream>

#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/cli/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/snapshot.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

int run_snapshot(int argc, char** argv, int first) {
  Args args(argc, argv, first, {"--input", "--config"});
  const std::string input_path = args.text("--input");
  const std::string config_path = args.text_or("--config", default_config_path());
  args.finish();
  const sim::Config config = load_validated_config(config_path);
  nlohmann::json input;
  if (input_path == "-") {
    try {
      std::cin >> input;
    } catch (const nlohmann::json::parse_error& e) {
      throw sim::ConfigError("stdin: malformed JSON: " + std::string(e.what()));
    }
  } else {
    std::ifstream in(input_path);
    if (!in) throw sim::ConfigError(input_path + ": cannot open input file");
    try {
      in >> input;
    } catch (const nlohmann::json::parse_error& e) {
      throw sim::ConfigError(input_path + ": malformed JSON: " + e.what());
    }
  }
  try {
    std::cout << sim::evaluate_snapshot(input, config).dump(2) << "\n";
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(input_path + ": " + e.what());
  }
  return 0;
}

}  // namespace isac::cli
