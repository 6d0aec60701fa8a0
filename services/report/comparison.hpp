// The comparison table (no Torch): policies evaluated on unseen seeds, per seed the mean
// over its episodes, then the mean and std over seeds of coverage, instant coverage,
// efficiency and discounted reward; the scripted baselines' rows and their coverage levels
// (the reference lines of the coverage figures); the table as CSV, markdown and JSON, all
// driven by one table of its metrics.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::report {

// One row: a policy and its metrics (mean and std over evaluation seeds).
struct ComparisonRow {
  std::string policy;
  sim::MeanStd coverage, efficiency, discounted_reward;
  // Share of targets sensed per step, averaged over the episode (EpisodeResult::instant_coverage_mean).
  sim::MeanStd instant_coverage;
};

// One metric column of the table.
struct ComparisonMetric {
  // Name in the CSV and JSON (<name>_mean, <name>_std) and the markdown header.
  const char* name;
  const char* markdown_header;
  // The member, and the episode result it averages.
  sim::MeanStd ComparisonRow::*member;
  double sim::EpisodeResult::*result;
  // The markdown shows it in percent.
  bool percent;
};

// Every metric, in column order.
const std::vector<ComparisonMetric>& comparison_metrics();

// Plays a policy's evaluation episodes for one seed.
using PlayEpisodes = std::function<std::vector<sim::EpisodeResult>(uint64_t seed)>;

// The row of `policy`: play(first_seed + s) for s < eval_seeds.
ComparisonRow evaluate_row(const std::string& policy, uint64_t first_seed, int eval_seeds, const PlayEpisodes& play);
// The rows of the scripted baselines (scripted::scripted_baseline_names(): random, greedy,
// lawnmower), eval_episodes per seed.
std::vector<ComparisonRow> scripted_rows(const sim::Model& model, uint64_t first_seed, int eval_seeds,
                                         int eval_episodes);

// A scripted baseline's coverage levels on one scenario: per evaluation seed the mean over its
// episodes, then the mean over seeds (as in evaluate_row), of both coverage measures.
struct ScriptedLevel {
  // A name of scripted::scripted_baseline_names().
  std::string policy;
  // Episode coverage (share of targets sensed at least once) and instant coverage (share
  // sensed per step, averaged over the episode), both in [0, 1].
  double coverage = 0, instant_coverage = 0;
};

// The levels of every scripted baseline (scripted::scripted_baseline_names(), registry order) over seeds first_seed ..
// first_seed + eval_seeds - 1, eval_episodes each, played by scripted::run_scripted_episodes
// (the code path of `isac eval --policy random|greedy|lawnmower --seed S`).
std::vector<ScriptedLevel> scripted_levels(const sim::Model& model, uint64_t first_seed, int eval_seeds,
                                           int eval_episodes);

// The table as CSV (header "policy,<metric>_mean,<metric>_std,..."), as markdown under the
// heading "policy (<scenario>)", and as a JSON array of row objects.
std::string comparison_csv(const std::vector<ComparisonRow>& rows);
std::string comparison_markdown(const std::vector<ComparisonRow>& rows, const std::string& scenario);
nlohmann::json comparison_json(const std::vector<ComparisonRow>& rows);

}  // namespace isac::report
