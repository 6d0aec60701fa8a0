// isac checkpoint FILE [--config FILE] --json: what a checkpoint holds (its network sizes, the
// scenario it was trained on, its size and SHA-256), and with --config whether it fits that
// scenario, naming every size that differs. isac-twin asks it before it activates a
// checkpoint for the live swarm (the twin itself has no LibTorch). Built only with LibTorch.
#include <filesystem>
#include <iostream>

#include "agents/policy/policy.hpp"
#include "services/cli/args.hpp"
#include "services/digest/sha256.hpp"
#include "services/scenario/validated_config.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

int run_checkpoint(int argc, char** argv, int first) {
  Args args(argc, argv, first, {"--config"}, {"--json"});
  const std::string config_path = args.text_or("--config", "");
  const bool json = args.has("--json");
  if (args.positional().size() != 1) throw UsageError("expected exactly one checkpoint FILE");
  const std::string file = args.positional().front();
  const policy::Policy policy = policy::Policy::load(file);
  const policy::PolicyConfig& c = policy.config();
  nlohmann::json out = {{"path", file},
                        {"bytes", std::filesystem::file_size(file)},
                        {"sha256", digest::sha256_file_hex(file)},
                        {"parameters", policy.num_parameters()},
                        {"policy",
                         {{"obs_size", c.obs_size},
                          {"message_size", c.message_size},
                          {"num_powers", c.num_powers},
                          {"num_uavs", c.num_uavs},
                          {"num_heads", c.num_heads},
                          {"decoder_hidden", c.decoder_hidden},
                          {"previous_move", c.previous_move},
                          {"step_fraction_steps", c.step_fraction_steps},
                          {"uav_index", c.uav_index}}}};
  if (!config_path.empty()) {
    const sim::Model model = sim::make_model(scenario::load_validated_config(config_path));
    nlohmann::json misfit = nlohmann::json::array();
    const auto compare = [&](const char* field, int stored, int scenario) {
      if (stored != scenario) misfit.push_back({{"field", field}, {"checkpoint", stored}, {"scenario", scenario}});
    };
    compare("obs_size", c.obs_size, model.obs_size);
    compare("message_size", c.message_size, model.message_size);
    compare("num_powers", c.num_powers, model.num_powers);
    if (c.uav_index) compare("num_uavs", c.num_uavs, model.num_uavs);  // the UAV-index input's width
    out["fits"] = misfit.empty();
    out["misfit"] = misfit;
  }
  if (json) {
    std::cout << out.dump() << std::endl;
  } else {
    std::cout << out.dump(2) << std::endl;
  }
  return 0;
}

}  // namespace isac::cli
