#include "services/scenario/validated_config.hpp"

#include "agents/policy/policy_config.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/sim/world.hpp"
#include "services/train/train_config.hpp"

namespace isac::scenario {

void validate_whole_config(const sim::Config& config, const std::string& origin) {
  try {
    policy::parse_policy_config(config);
    train::parse_train_section(config);
    sim::check_batch_state_fits(sim::make_model(config), 1);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(origin + ": " + e.what());
  }
}

sim::Config load_validated_config(const std::string& path) {
  sim::Config config = sim::load_config(path);
  validate_whole_config(config, path);
  return config;
}

}  // namespace isac::scenario
