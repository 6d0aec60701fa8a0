// uav_decision: what one agent process spends deciding for B UAVs per step with the learned
// policy, one forward per UAV (policy::UavActor, batch 1) against one forward over the B UAVs
// (policy::UavGroupActor, what isac-agent runs), at swarm sizes M, with all M - 1 messages or
// the n strongest (comm.max_received_messages). Inputs are a real episode's observations.
// Prints µs per UAV-step, best of --repeats rounds.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "agents/policy/policy.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// The comma-separated non-negative integers of `flag`.
std::vector<int> int_list(const std::string& flag, const std::string& text) {
  std::vector<int> values;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    size_t used = 0;
    int v = -1;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || v < 0) {
      throw isac::cli::UsageError(flag + " = \"" + text + "\": expected a comma-separated list of integers >= 0");
    }
    values.push_back(v);
  }
  return values;
}

// µs per UAV-step of `rounds` steps for UAVs 0..B-1: per-UAV actors, then one group.
std::pair<double, double> time_both(const isac::sim::Model& model, const isac::policy::Policy& policy, int uavs,
                                    int steps, int repeats) {
  using namespace isac;
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  sim::reset_env(model, state, 0, 1);
  const size_t per_rx = static_cast<size_t>(model.num_message_slots) * model.adapted_size;
  std::vector<std::unique_ptr<policy::UavActor>> single;
  policy::UavGroupActor group(policy, model.num_uavs, policy::PowerMode::kLearned, model.num_message_slots);
  for (int m = 0; m < uavs; ++m) {
    single.push_back(std::make_unique<policy::UavActor>(policy, model.num_uavs, policy::PowerMode::kLearned,
                                                        model.num_message_slots));
    single.back()->reset(1, 0, m);
    group.reset(1, 0, m);
  }
  std::vector<int> ids(uavs);
  std::iota(ids.begin(), ids.end(), 0);
  std::vector<policy::UavDecision> decisions;
  double best_single = std::numeric_limits<double>::max(), best_group = best_single;
  for (int r = 0; r < repeats; ++r) {
    double single_s = 0, group_s = 0;
    for (int t = 0; t < steps; ++t) {
      auto started = Clock::now();
      for (int m = 0; m < uavs; ++m) single[m]->act(&state.obs[m * model.obs_size], &state.adapted[m * per_rx]);
      single_s += std::chrono::duration<double>(Clock::now() - started).count();
      started = Clock::now();
      group.act(ids, state.obs.data(), state.adapted.data(), decisions);
      group_s += std::chrono::duration<double>(Clock::now() - started).count();
      for (int m = 0; m < uavs; ++m) {
        actions.move[m] = decisions[m].move;
        actions.power[m] = decisions[m].power;
      }
      sim::step(model, state, actions);
      if (state.done[0]) sim::reset_env(model, state, 0, 2 + r * steps + t);
    }
    best_single = std::min(best_single, single_s * 1e6 / (steps * uavs));
    best_group = std::min(best_group, group_s * 1e6 / (steps * uavs));
  }
  return {best_single, best_group};
}

}  // namespace

int main(int argc, char** argv) {
  const char* const usage =
      "uav_decision [--checkpoint FILE] [--config FILE] [--uavs 20,50,100] [--max-received 0,4] [--steps N] "
      "[--repeats R]";
  return isac::cli::run_with_exit_codes("uav_decision", usage, [&] {
    isac::cli::Args args(argc, argv, 1,
                         {"--checkpoint", "--config", "--uavs", "--max-received", "--steps", "--repeats"}, {});
    const std::string checkpoint = args.text_or("--checkpoint", "models/paper.pt");
    const std::string config_path = args.text_or("--config", isac::cli::default_config_path());
    const std::vector<int> counts = int_list("--uavs", args.text_or("--uavs", "20,50,100"));
    const std::vector<int> kept = int_list("--max-received", args.text_or("--max-received", "0,4"));
    const int steps = static_cast<int>(args.integer_or("--steps", 50, 1, 100000));
    const int repeats = static_cast<int>(args.integer_or("--repeats", 3, 1, 100));
    args.finish();
    const nlohmann::json base = isac::scenario::load_validated_config(config_path).source;
    const isac::policy::Policy policy = isac::policy::Policy::load(checkpoint);
    std::printf("   M  kept  B UAVs  per-UAV forwards us/UAV  one forward over B us/UAV  speed-up\n");
    for (int m : counts) {
      for (int n : kept) {
        nlohmann::json doc = base;
        doc["uav"]["count"] = m;
        if (n > 0) doc["comm"]["max_received_messages"] = n;
        const isac::sim::Model model = isac::sim::make_model(isac::sim::parse_config(doc));
        policy.check_compatible(model);
        for (int b : {m / 4, m / 2, m}) {
          if (b < 1) continue;
          const auto [single, group] = time_both(model, policy, b, steps, repeats);
          std::printf("%4d  %4d  %6d  %23.1f  %25.1f  %8.2f\n", m, model.num_message_slots, b, single, group,
                      single / group);
          std::fflush(stdout);
        }
      }
    }
    return 0;
  });
}
