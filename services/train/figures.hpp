// Figures: the paper's three results reproduced by training runs, the same runs on the
// moving-target (Figures 4 and 5), clustered-target (6 and 7) and corridor-target (8 and 9)
// scenarios, and the comparison of the learned swarm against every baseline and ablation.
// Each curve is the mean over several training seeds with a min-max band; every coverage
// figure draws the scripted baselines' levels (random, greedy, lawnmower on the same scenario
// and evaluation seeds) as dashed reference lines; each figure is a CSV and, when gnuplot is
// installed, a PNG. Backs `isac figures`. No Torch in this header.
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

// The scenario groups `isac figures` trains and draws (its --only): Figures 1-3 and the
// comparison on the base scenario ("paper"), and each targets scenario's pair of figures and
// comparison ("moving", "clusters", "corridors"; those also need their config file).
struct FiguresGroups {
  bool paper = true, moving = true, clusters = true, corridors = true;
};

// The groups named in a comma list ("clusters,corridors"); throws std::invalid_argument naming
// the bad name and the allowed ones (paper, moving, clusters, corridors) for an unknown or
// empty name, or an empty list.
FiguresGroups figures_groups_from_list(const std::string& list);

// What `isac figures` runs.
struct FiguresOptions {
  // Scenario every run starts from (targets.count and uav.count are varied).
  std::string config_path;
  // Moving-target scenario: the `targets` section of this JSON file replaces the base
  // scenario's (`isac figures` defaults to config/moving.json); empty: no moving-target runs.
  std::string moving_config_path;
  // Clustered- and corridor-target scenarios, the same way (`isac figures` defaults to
  // config/clusters.json and config/corridors.json); empty: no such runs.
  std::string clusters_config_path, corridors_config_path;
  // Which groups run; a targets group runs only when its config path is set too.
  FiguresGroups groups;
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

// A targets scenario: `base` with its targets section replaced by that of the JSON file
// `targets_config_path`; `what` names the scenario in errors ("the clustered-target
// scenario"); throws as moving_scenario_document does.
nlohmann::json targets_scenario_document(const nlohmann::json& base, const std::string& targets_config_path,
                                         const std::string& what);

// How a scenario's targets are placed and move, for summary.json: "static",
// "random_waypoint, 5-15 m/s, pauses 0-10 s", "corridors, 3 lanes 40 m wide, 5-15 m/s",
// "patrol, 2 loops, 5 m/s", with clustered placement first ("4 clusters, spread 60 m, centres
// drawn per episode; static"). With `for_title`, the same without underscores (gnuplot's
// enhanced text would set the letter after one as a subscript): "random waypoint 5-15 m/s".
// Throws sim::ConfigError when `scenario` is not a valid scenario.
std::string motion_text(const nlohmann::json& scenario, bool for_title = false);

}  // namespace isac::train
