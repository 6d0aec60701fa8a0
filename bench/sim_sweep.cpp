// sim_sweep: the world model's cost table. For every M in --uavs and q in --targets it steps
// --envs environments under random actions (resets included) for about --cell-ms ms,
// times each part of the step (StepProfile), prints one row per cell and fits the exponents
// of the time per env-step by log-log least squares: t ~ M^a at each q and t ~ q^b at each M.
// A cell whose arrays do not fit in memory is reported as skipped, naming what it needs.
//   sim_sweep [--uavs 5,20,100,300,1000] [--targets 10,100,1000,10000] [--envs 1]
//             [--cell-ms 3000] [--config FILE] [--json]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/json_reader.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/sim/throughput.hpp"
#include "services/sim/world.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// One cell of the table.
struct Cell {
  int uavs = 0, targets = 0;
  // Empty when it ran; else why not.
  std::string skipped;
  long env_steps = 0;
  // Microseconds per env-step in all, and per part.
  double total_us = 0, move_us = 0, sensing_us = 0, radio_us = 0, messages_us = 0, observations_us = 0, resets_us = 0;
  // Bytes of the batch's arrays.
  double state_bytes = 0;
};

// Comma-separated integers, e.g. "5,20,100".
std::vector<int> parse_list(const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::stoi(item));
  return out;
}

// Steps one cell until `cell_seconds` have passed (at least one step per environment).
Cell run_cell(isac::sim::Config config, int uavs, int targets, int envs, double cell_seconds) {
  using namespace isac::sim;
  Cell cell;
  cell.uavs = uavs;
  cell.targets = targets;
  config.uav.count = uavs;
  config.targets.count = targets;
  const Model model = make_model(config);
  cell.state_bytes = batch_state_bytes(model, envs);
  BatchState state;
  try {
    state = make_batch_state(model, envs);
  } catch (const ConfigError& e) {
    cell.skipped = e.what();
    return cell;
  }
  BatchActions actions = make_batch_actions(model, envs);
  Rng rng(1);
  reset_all(model, state, 1);
  long episode = envs;
  StepProfile profile;
  double resets_s = 0;
  const auto t0 = Clock::now();
  double elapsed_s = 0;
  do {
    randomize_actions(model, actions, rng);
    for (int e = 0; e < envs; ++e) step_env_profiled(model, state, actions, e, profile);
    const auto before_resets = Clock::now();
    for (int e = 0; e < envs; ++e) {
      if (state.done[e]) reset_env(model, state, e, episode_world_seed(1, episode++));
    }
    const auto now = Clock::now();
    resets_s += std::chrono::duration<double>(now - before_resets).count();
    elapsed_s = std::chrono::duration<double>(now - t0).count();
  } while (elapsed_s < cell_seconds);
  const double per_us = 1e6 / static_cast<double>(profile.env_steps);
  cell.env_steps = profile.env_steps;
  cell.total_us = elapsed_s * per_us;
  cell.move_us = profile.move_s * per_us;
  cell.sensing_us = profile.sensing_s * per_us;
  cell.radio_us = profile.radio_s * per_us;
  cell.messages_us = profile.messages_s * per_us;
  cell.observations_us = profile.observations_s * per_us;
  cell.resets_us = resets_s * per_us;
  return cell;
}

// Slope of log(y) against log(x) by least squares; NaN with fewer than two points.
double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 2) return std::nan("");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    isac::cli::Args args(argc, argv, 1, {"--uavs", "--targets", "--envs", "--cell-ms", "--config"}, {"--json"});
    const std::vector<int> uav_counts = parse_list(args.text_or("--uavs", "5,20,100,300,1000"));
    const std::vector<int> target_counts = parse_list(args.text_or("--targets", "10,100,1000,10000"));
    const int envs = static_cast<int>(args.integer_or("--envs", 1, 1, 100000));
    const double cell_seconds = static_cast<double>(args.integer_or("--cell-ms", 3000, 1, 3600000)) / 1000.0;
    const isac::sim::Config config =
        isac::scenario::load_validated_config(args.text_or("--config", isac::cli::default_config_path()));
    const bool json = args.has("--json");
    args.finish();

    std::vector<Cell> cells;
    if (!json) {
      std::printf(
          "| M | q | env-steps | us/env-step | move | sensing | radio | messages | observations | resets | "
          "state MiB |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    for (int m : uav_counts) {
      for (int q : target_counts) {
        cells.push_back(run_cell(config, m, q, envs, cell_seconds));
        const Cell& c = cells.back();
        if (json) continue;
        if (!c.skipped.empty()) {
          std::printf("| %d | %d | skipped: %s |\n", m, q, c.skipped.c_str());
        } else {
          std::printf("| %d | %d | %ld | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f |\n", m, q, c.env_steps,
                      c.total_us, c.move_us, c.sensing_us, c.radio_us, c.messages_us, c.observations_us, c.resets_us,
                      c.state_bytes / (1024.0 * 1024.0));
        }
        std::fflush(stdout);
      }
    }
    // Exponents: t ~ M^a at fixed q, t ~ q^b at fixed M.
    std::map<int, std::pair<std::vector<double>, std::vector<double>>> by_q, by_m;
    for (const Cell& c : cells) {
      if (!c.skipped.empty()) continue;
      by_q[c.targets].first.push_back(c.uavs);
      by_q[c.targets].second.push_back(c.total_us);
      by_m[c.uavs].first.push_back(c.targets);
      by_m[c.uavs].second.push_back(c.total_us);
    }
    nlohmann::json out = {{"envs", envs}, {"cell_seconds", cell_seconds}};
    out["cells"] = nlohmann::json::array();
    for (const Cell& c : cells) {
      out["cells"].push_back({{"uavs", c.uavs},
                              {"targets", c.targets},
                              {"skipped", c.skipped},
                              {"env_steps", c.env_steps},
                              {"us_per_env_step", c.total_us},
                              {"parts_us_per_env_step",
                               {{"move", c.move_us},
                                {"sensing", c.sensing_us},
                                {"radio", c.radio_us},
                                {"messages", c.messages_us},
                                {"observations", c.observations_us},
                                {"resets", c.resets_us}}},
                              {"state_bytes", c.state_bytes}});
    }
    if (!json) std::printf("\nFitted exponents of us/env-step (log-log least squares):\n");
    for (const auto& [q, xy] : by_q) {
      const double a = log_log_slope(xy.first, xy.second);
      out["exponent_in_uavs"][std::to_string(q)] = a;
      if (!json) std::printf("  q = %d: t ~ M^%.2f\n", q, a);
    }
    for (const auto& [m, xy] : by_m) {
      const double b = log_log_slope(xy.first, xy.second);
      out["exponent_in_targets"][std::to_string(m)] = b;
      if (!json) std::printf("  M = %d: t ~ q^%.2f\n", m, b);
    }
    if (json) std::cout << out.dump() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_sweep: %s\n", e.what());
    return 2;
  }
}
