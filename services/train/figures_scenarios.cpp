// The figures of `isac figures` (no Torch): Figures 1-3 on the base scenario, and per targets
// scenario (moving, clustered, corridor targets) its coverage and instant-coverage figures with
// the scripted baselines' lines; the table of those scenarios, and the text of how a
// scenario's targets are placed and move (motion_text).
#include <cstdio>
#include <stdexcept>
#include <string>

#include "services/report/figure.hpp"
#include "services/sim/config.hpp"
#include "services/train/figures_runs.hpp"

namespace isac::train {

namespace {

// "5-15 m/s", or "5 m/s" when both ends are equal.
std::string range_text(double min, double max, const char* unit) {
  char text[96];
  if (min == max) {
    std::snprintf(text, sizeof text, "%g %s", min, unit);
  } else {
    std::snprintf(text, sizeof text, "%g-%g %s", min, max, unit);
  }
  return text;
}

// "3 lanes", "1 lane".
std::string count_text(size_t n, const char* singular) {
  std::string text = std::to_string(n);
  text += " ";
  text += singular;
  if (n != 1) text += "s";
  return text;
}

// How the targets move (motion_text without the placement).
std::string moving_text(const sim::TargetsConfig& t, bool for_title) {
  const std::string speed = range_text(t.speed_min_mps, t.speed_max_mps, "m/s");
  switch (t.motion) {
    case sim::TargetMotion::kStatic:
      return "static";
    case sim::TargetMotion::kRandomWaypoint: {
      if (for_title) return "random waypoint " + speed;
      const std::string pauses =
          t.pause_max_s > 0 ? "pauses " + range_text(t.pause_min_s, t.pause_max_s, "s") : std::string("no pauses");
      return "random_waypoint, " + speed + ", " + pauses;
    }
    case sim::TargetMotion::kCorridors: {
      char width[64];
      std::snprintf(width, sizeof width, " %g m wide, ", t.corridor_width_m);
      const size_t lanes = t.corridor_lanes_m.size() / 4;
      return (for_title ? count_text(lanes, "corridor") : "corridors, " + count_text(lanes, "lane")) + width + speed;
    }
    case sim::TargetMotion::kPatrol: {
      const size_t loops = t.patrol_loops_m.size() / 3;
      return (for_title ? count_text(loops, "patrol loop") : "patrol, " + count_text(loops, "loop")) + ", " + speed;
    }
  }
  return "static";
}

}  // namespace

std::string motion_text(const nlohmann::json& scenario, bool for_title) {
  const sim::TargetsConfig t = sim::parse_config(scenario).targets;
  const std::string motion = moving_text(t, for_title);
  if (t.placement != sim::TargetPlacement::kClusters) return motion;
  char spread[64];
  std::snprintf(spread, sizeof spread, for_title ? " of spread %g m" : ", spread %g m", t.cluster_spread_m);
  const std::string centres = t.cluster_centers_m.empty() ? "centres drawn per episode" : "fixed centres";
  return count_text(static_cast<size_t>(t.cluster_count), "cluster") + spread + ", " + centres +
         (for_title ? ", " : "; ") + motion;
}

namespace figures_detail {

const std::vector<TargetsScenarioInfo>& targets_scenarios() {
  static const std::vector<TargetsScenarioInfo> table = {
      {TargetsScenario::kMoving, "moving", "the moving-target scenario", "Moving targets", "moving targets",
       "fig4_moving_coverage", "figure4", "fig5_moving_instant_coverage", "figure5", "comparison_moving",
       &FiguresOptions::moving_config_path, &FiguresGroups::moving},
      {TargetsScenario::kClusters, "clusters", "the clustered-target scenario", "Clustered targets",
       "clustered targets", "fig6_clusters_coverage", "figure6", "fig7_clusters_instant_coverage", "figure7",
       "comparison_clusters", &FiguresOptions::clusters_config_path, &FiguresGroups::clusters},
      {TargetsScenario::kCorridors, "corridors", "the corridor-target scenario", "Corridor targets", "corridor targets",
       "fig8_corridors_coverage", "figure8", "fig9_corridors_instant_coverage", "figure9", "comparison_corridors",
       &FiguresOptions::corridors_config_path, &FiguresGroups::corridors},
  };
  return table;
}

const TargetsScenarioInfo& targets_scenario(TargetsScenario kind) {
  for (const auto& info : targets_scenarios()) {
    if (info.kind == kind) return info;
  }
  throw std::logic_error("targets_scenario: not a targets scenario");
}

int Scenarios::target_count(TargetsScenario kind) const {
  const nlohmann::json& t = of(kind)["targets"];
  return t.contains("count") && t["count"].is_number_integer() ? t["count"].get<int>() : 100;
}

std::string RunSpec::scenario() const {
  std::string n = kind == TargetsScenario::kBase ? "" : std::string(targets_scenario(kind).name) + "_";
  n += "M";  // appended piecewise: GCC 12 warns (-Wrestrict) on "M" + ..
  n += std::to_string(num_uavs);
  n += "_q";
  n += std::to_string(num_targets);
  return n;
}

std::string RunSpec::name() const {
  std::string n = scenario();
  n += "_s";
  n += std::to_string(seed);
  return n;
}

std::vector<const RunResult*> Runs::of(int M, int q, TargetsScenario kind) const {
  std::vector<const RunResult*> out;
  for (size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].num_uavs == M && specs[i].num_targets == q && specs[i].kind == kind) out.push_back(&results[i]);
  }
  return out;
}

namespace {

// What the coverage figures measure (summary.json's "measure"; the titles say it too).
constexpr const char* kEpisodeCoverageMeasure =
    "coverage: share of targets sensed at least once in the episode; curves: mean over training seeds of the "
    "epoch's training episodes, band min-max over seeds; dashed: scripted baselines on the evaluation seeds";
constexpr const char* kInstantCoverageMeasure =
    "instant_coverage: share of targets sensed per step, averaged over the episode's steps; curves: mean over "
    "training seeds of the epoch's training episodes, band min-max over seeds; dashed: scripted baselines on the "
    "evaluation seeds";

// Per run, the values of one statistic per epoch, times `scale`.
std::vector<std::vector<double>> curves_of(const std::vector<const RunResult*>& runs, double EpochStats::*field,
                                           double scale) {
  std::vector<std::vector<double>> curves;
  for (const auto* r : runs) {
    curves.emplace_back();
    for (const EpochStats& s : r->epochs) curves.back().push_back(s.*field * scale);
  }
  return curves;
}

// The reference lines of curve `curve` (label prefix `label`) from one scenario's levels, in percent.
void add_references(report::Figure& figure, const std::string& label, int curve,
                    const std::vector<report::ScriptedLevel>& levels, double report::ScriptedLevel::*measure) {
  int dash = 2;
  for (const auto& l : levels) figure.references.push_back({label + "_" + l.policy, 100 * (l.*measure), curve, dash++});
}

// A figure with its texts and no curves yet.
report::Figure empty_figure(const std::string& stem, const std::string& title, const std::string& ylabel,
                            const std::string& measure) {
  report::Figure f;
  f.stem = stem;
  f.title = title;
  f.ylabel = ylabel;
  f.measure = measure;
  return f;
}

}  // namespace

void write_paper_figures(const Runs& runs, const ReferenceLevels& levels, const FiguresOptions& o, bool plot,
                         nlohmann::json& summary) {
  report::Figure coverage =
      empty_figure("fig1_coverage", "Episode coverage vs epoch (M = 5); dashed: scripted baselines",
                   "episode coverage (% of targets sensed at least once)", kEpisodeCoverageMeasure);
  for (int q : o.q_values) {
    coverage.labels.push_back("q");
    coverage.labels.back() += std::to_string(q);
    coverage.bands.push_back(report::band_of(curves_of(runs.of(kFigureUavs, q), &EpochStats::coverage, 100)));
    const RunSpec scenario{kFigureUavs, q, 1, TargetsScenario::kBase};
    add_references(coverage, coverage.labels.back(), static_cast<int>(coverage.labels.size()) - 1,
                   levels.at(scenario.scenario()), &report::ScriptedLevel::coverage);
  }
  summary["figure1"] = report::write_figure(o.out_dir, coverage, plot);
  report::Figure reward =
      empty_figure("fig2_reward", "Discounted cumulative reward vs epoch (q = 100)", "discounted reward", "");
  report::Figure efficiency =
      empty_figure("fig3_efficiency", "Messages decoded (SINR >= Gamma_2) vs epoch (q = 100)", "efficiency (%)", "");
  for (int M : o.m_values) {
    reward.labels.push_back("M");
    reward.labels.back() += std::to_string(M);
    reward.bands.push_back(report::band_of(curves_of(runs.of(M, 100), &EpochStats::discounted_reward, 1)));
    efficiency.bands.push_back(report::band_of(curves_of(runs.of(M, 100), &EpochStats::efficiency, 100)));
  }
  efficiency.labels = reward.labels;
  summary["figure2"] = report::write_figure(o.out_dir, reward, plot);
  summary["figure3"] = report::write_figure(o.out_dir, efficiency, plot);
}

void write_targets_figures(const Scenarios& scenarios, const TargetsScenarioInfo& info, const Runs& runs,
                           const ReferenceLevels& levels, const FiguresOptions& o, bool plot, nlohmann::json& summary) {
  const nlohmann::json& document = scenarios.of(info.kind);
  const RunSpec spec{kFigureUavs, scenarios.target_count(info.kind), 1, info.kind};
  const auto scenario_runs = runs.of(spec.num_uavs, spec.num_targets, info.kind);
  const std::string where = " vs epoch (M = " + std::to_string(spec.num_uavs) +
                            ", q = " + std::to_string(spec.num_targets) + "; " + motion_text(document, true) + ")";
  report::Figure coverage =
      empty_figure(info.coverage_stem, std::string(info.title) + ": episode coverage" + where,
                   "episode coverage (% of targets sensed at least once)", kEpisodeCoverageMeasure);
  report::Figure instant = empty_figure(info.instant_stem, std::string(info.title) + ": instant coverage" + where,
                                        "instant coverage (% sensed per step, averaged)", kInstantCoverageMeasure);
  coverage.labels = instant.labels = {info.name};
  coverage.bands.push_back(report::band_of(curves_of(scenario_runs, &EpochStats::coverage, 100)));
  instant.bands.push_back(report::band_of(curves_of(scenario_runs, &EpochStats::instant_coverage, 100)));
  const auto& scenario_levels = levels.at(spec.scenario());
  add_references(coverage, info.name, 0, scenario_levels, &report::ScriptedLevel::coverage);
  add_references(instant, info.name, 0, scenario_levels, &report::ScriptedLevel::instant_coverage);
  summary[info.coverage_key] = report::write_figure(o.out_dir, coverage, plot);
  summary[info.instant_key] = report::write_figure(o.out_dir, instant, plot);
  summary[info.name] = {{"config", o.*info.config_path},
                        {"scenario", spec.scenario()},
                        {"motion", motion_text(document)},
                        {"coverage", summary[info.coverage_key]["curves"][info.name]},
                        {"instant_coverage", summary[info.instant_key]["curves"][info.name]}};
}

}  // namespace figures_detail

}  // namespace isac::train
