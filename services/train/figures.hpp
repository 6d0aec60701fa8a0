// Figures: the paper's three results reproduced by training runs, the same runs on a
// moving-target scenario (Figures 4 and 5), and the comparison of the learned swarm against
// every baseline and ablation. Each curve is the mean over several training seeds with a
// min-max band; every coverage figure draws the scripted baselines' levels (random, greedy,
// lawnmower on the same scenario and evaluation seeds) as dashed reference lines; each figure
// is a CSV and, when gnuplot is installed, a PNG. Backs `isac figures`. No Torch in this header.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::train {

// The first evaluation seed of the comparison and of the reference levels (seeds far from
// the training seeds 1..seeds).
inline constexpr uint64_t kFiguresFirstEvalSeed = 100001;

// What `isac figures` runs.
struct FiguresOptions {
  // Scenario every run starts from (targets.count and uav.count are varied).
  std::string config_path;
  // Moving-target scenario: the `targets` section of this JSON file replaces the base
  // scenario's (`isac figures` defaults to config/moving.json); empty: no moving-target runs.
  std::string moving_config_path;
  // Output folder (created): fig*.csv, fig*.png, comparison.csv/.md, summary.json, runs/.
  std::string out_dir;
  // Epochs per training run.
  int epochs = 150;
  // Training seeds per curve (1, 2, ...).
  int seeds = 5;
  // Overrides train.episodes_per_epoch when > 0 (must be a multiple of batch_episodes).
  int episodes_per_epoch = 0;
  // Figure 1: coverage vs epoch for these q at M = 5.
  std::vector<int> q_values{25, 50, 75, 100};
  // Figure 2: discounted reward vs epoch for these M at q = 100.
  std::vector<int> m_values{2, 3, 4, 5, 6};
  // Comparison table and reference levels: evaluation seeds (never training seeds) and
  // episodes per seed.
  int eval_seeds = 5;
  int eval_episodes = 10;
  // Training runs in parallel (one Torch thread each).
  int jobs = 2;
  // Progress lines (one per finished epoch of any run).
  std::function<void(const std::string&)> progress;
};

// Runs every training run and evaluation and writes the figures; returns summary.json's
// content (final values per curve, the reference levels and the comparison table).
nlohmann::json run_figures(const FiguresOptions& options);

// The scenario document of one training run: `base` with num_uavs UAVs, num_targets targets
// and options.epochs epochs; when that differs from base's train.epochs, the schedule keys
// train.comm_perfect_epochs and train.comm_bonus_start_epoch scale in proportion.
nlohmann::json figures_run_document(const nlohmann::json& base, int num_uavs, int num_targets,
                                    const FiguresOptions& options);

// The moving-target scenario: `base` with its targets section replaced by that of the JSON
// file `moving_config_path`; throws sim::ConfigError naming the file when it cannot be read,
// has no targets object, or makes an invalid scenario.
nlohmann::json moving_scenario_document(const nlohmann::json& base, const std::string& moving_config_path);

}  // namespace isac::train
