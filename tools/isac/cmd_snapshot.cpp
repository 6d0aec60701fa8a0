// isac snapshot: one frozen geometry in, its sensing and radio links out (JSON).
#include <iostream>
#include <iterator>
#include <string>

#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/snapshot.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

int run_snapshot(int argc, char** argv, int first) {
  Args args(argc, argv, first, {"--input", "--config"});
  const std::string input_path = args.text("--input");
  const std::string config_path = args.text_or("--config", default_config_path());
  args.finish();
  const sim::Config config = scenario::load_validated_config(config_path);
  const nlohmann::json input =
      input_path == "-" ? sim::parse_json_text(std::string(std::istreambuf_iterator<char>(std::cin), {}), "stdin")
                        : sim::read_json_file(input_path);
  try {
    std::cout << sim::evaluate_snapshot(input, config).dump(2) << "\n";
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(input_path + ": " + e.what());
  }
  return 0;
}

}  // namespace isac::cli
