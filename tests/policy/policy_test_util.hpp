// Helpers of the policy and trainer tests: the shipped scenario and a small toy variant
// built through the JSON document (so Config::source describes it, as checkpoints need), and
// a policy's mean coverage on evaluation episodes.
#pragma once

#include <string>

#include "agents/policy/policy.hpp"
#include "services/sim/config.hpp"

namespace isac::policy::testing {

// The shipped paper scenario as a JSON document.
inline nlohmann::json paper_document() { return sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json").source; }

// A small, fast scenario: 3 UAVs, 30 targets on 300 m x 300 m, 20 steps, q_max 4.
inline nlohmann::json toy_document() {
  nlohmann::json d = paper_document();
  d["area"] = {{"width_m", 300}, {"height_m", 300}};
  d["episode"]["max_steps"] = 20;
  d["uav"]["count"] = 3;
  d["uav"]["q_max"] = 4;
  d["targets"]["count"] = 30;
  d["base_stations"] =
      nlohmann::json::array({{{"x_m", 75}, {"y_m", 75}, {"z_m", 25}}, {{"x_m", 225}, {"y_m", 225}, {"z_m", 25}}});
  d["train"]["batch_episodes"] = 4;
  d["train"]["episodes_per_epoch"] = 8;
  d["train"]["learning_rate"] = 1e-3;
  return d;
}

// The toy scenario parsed.
inline sim::Config toy_config() { return sim::parse_config(toy_document()); }

// Mean episode coverage of `policy` on `episodes` episodes of `model` from run seed `seed`
// (channel messages, learned power, sampled actions: what `isac eval` plays).
inline double mean_coverage(const sim::Model& model, const Policy& policy, int episodes, uint64_t seed) {
  double sum = 0;
  const auto results = run_policy_episodes(model, policy, CommMode::kChannel, PowerMode::kLearned, episodes, seed);
  for (const auto& r : results) sum += r.coverage / results.size();
  return sum;
}

}  // namespace isac::policy::testing
