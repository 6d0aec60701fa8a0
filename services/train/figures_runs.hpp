// What the two halves of `isac figures` share (internal to isac_train, no Torch): the scenarios
// a run trains on (the base one and the moving, clustered and corridor targets scenarios), the
// runs' names and results, and the scripted reference levels. figures.cpp trains and evaluates;
// figures_scenarios.cpp names the targets scenarios and draws every figure.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/report/comparison.hpp"
#include "services/train/epoch_stats.hpp"
#include "services/train/figures.hpp"

namespace isac::train::figures_detail {

// Evaluation seeds start far from the training seeds 1..seeds.
inline constexpr uint64_t kFirstEvalSeed = kFiguresFirstEvalSeed;

// The UAV count of Figure 1, of the targets scenarios' figures and of the comparisons.
inline constexpr int kFigureUavs = 5;

// The scenario a run trains on: the base one, or the base one with a targets section replaced.
enum class TargetsScenario { kBase, kMoving, kClusters, kCorridors };

// A targets scenario's names, files and option fields.
struct TargetsScenarioInfo {
  TargetsScenario kind;
  // The --only group, the curve label, the runs' prefix ("moving_M5_q100_s1") and the summary key.
  const char* name;
  // In errors ("the moving-target scenario"), figure titles ("Moving targets") and the
  // comparison's heading ("moving targets").
  const char* what;
  const char* title;
  const char* heading;
  // The two figures' stems and summary keys (coverage, then instant coverage).
  const char* coverage_stem;
  const char* coverage_key;
  const char* instant_stem;
  const char* instant_key;
  // The comparison's stem (<stem>.csv/.md and summary[stem]).
  const char* comparison_stem;
  // Its config file in the options (empty: off) and its group.
  std::string FiguresOptions::*config_path;
  bool FiguresGroups::*group;
};

// The targets scenarios in run and figure order: moving (Figures 4, 5), clusters (6, 7),
// corridors (8, 9).
const std::vector<TargetsScenarioInfo>& targets_scenarios();

// The entry of `kind` (not kBase) in targets_scenarios().
const TargetsScenarioInfo& targets_scenario(TargetsScenario kind);

// The base scenario and the targets scenarios asked for (by options and groups).
struct Scenarios {
  nlohmann::json base;
  std::map<TargetsScenario, nlohmann::json> targets;
  // Whether `kind` runs (kBase: always).
  bool has(TargetsScenario kind) const { return kind == TargetsScenario::kBase || targets.count(kind) > 0; }
  // The document of `kind` (which must run).
  const nlohmann::json& of(TargetsScenario kind) const {
    return kind == TargetsScenario::kBase ? base : targets.at(kind);
  }
  // The target count of `kind`'s runs: its targets section's count, else 100.
  int target_count(TargetsScenario kind) const;
};

// One training run: M, q, seed and scenario.
struct RunSpec {
  int num_uavs = 5, num_targets = 100, seed = 1;
  TargetsScenario kind = TargetsScenario::kBase;
  // The scenario's name: "M5_q100", or with the targets scenario's prefix ("moving_M5_q100").
  std::string scenario() const;
  // The run's name: the scenario's and the seed, "M5_q100_s1".
  std::string name() const;
};

// What a finished run left: its epochs' statistics and its checkpoint's path.
struct RunResult {
  std::vector<EpochStats> epochs;
  std::string checkpoint;
};

// The finished runs, looked up by (M, q, scenario).
struct Runs {
  const std::vector<RunSpec>& specs;
  const std::vector<RunResult>& results;
  // Every seed's run of M UAVs and q targets on scenario `kind`.
  std::vector<const RunResult*> of(int M, int q, TargetsScenario kind = TargetsScenario::kBase) const;
};

// The scripted baselines' levels per scenario name (RunSpec::scenario()).
using ReferenceLevels = std::map<std::string, std::vector<report::ScriptedLevel>>;

// Figures 1-3 (with the paper group); their entries go to summary["figure1" .. "figure3"].
void write_paper_figures(const Runs& runs, const ReferenceLevels& levels, const FiguresOptions& o, bool plot,
                         nlohmann::json& summary);

// The two coverage figures of targets scenario `info` (which ran), with the baselines' lines;
// their entries go to summary[info.coverage_key], summary[info.instant_key] and summary[info.name].
void write_targets_figures(const Scenarios& scenarios, const TargetsScenarioInfo& info, const Runs& runs,
                           const ReferenceLevels& levels, const FiguresOptions& o, bool plot, nlohmann::json& summary);

}  // namespace isac::train::figures_detail
