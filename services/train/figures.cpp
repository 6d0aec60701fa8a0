// Torch-free orchestration of `isac figures`: the training runs (static and moving targets)
// in worker threads through train::Trainer and the trained policies' evaluation episodes;
// the figures, the baselines' reference levels and the comparison table come from isac_report.
#include "services/train/figures.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "agents/policy/policy.hpp"
#include "services/report/comparison.hpp"
#include "services/report/figure.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/json_reader.hpp"
#include "services/train/trainer.hpp"

namespace isac::train {

namespace {

namespace fs = std::filesystem;

// Evaluation seeds start far from the training seeds 1..seeds.
constexpr uint64_t kFirstEvalSeed = kFiguresFirstEvalSeed;

// The UAV count of Figure 1, of the moving-target figures and of the comparison.
constexpr int kFigureUavs = 5;

// What the coverage figures measure (summary.json's "measure"; the titles say it too).
constexpr const char* kEpisodeCoverageMeasure =
    "coverage: share of targets sensed at least once in the episode; curves: mean over training seeds of the "
    "epoch's training episodes, band min-max over seeds; dashed: scripted baselines on the evaluation seeds";
constexpr const char* kInstantCoverageMeasure =
    "instant_coverage: share of targets sensed per step, averaged over the episode's steps; curves: mean over "
    "training seeds of the epoch's training episodes, band min-max over seeds; dashed: scripted baselines on the "
    "evaluation seeds";

// The base scenario and, when asked for, the moving-target one (null otherwise).
struct Scenarios {
  nlohmann::json base, moving;
};

struct RunSpec {
  int num_uavs = 5, num_targets = 100, seed = 1;
  // On the moving-target scenario.
  bool moving = false;
  // The scenario's name: "M5_q100", or "moving_M5_q100".
  std::string scenario() const {
    std::string n = moving ? "moving_M" : "M";  // appended piecewise: GCC 12 warns (-Wrestrict) on "M" + ..
    n += std::to_string(num_uavs);
    n += "_q";
    n += std::to_string(num_targets);
    return n;
  }
  // The run's name: the scenario's and the seed, "M5_q100_s1".
  std::string name() const {
    std::string n = scenario();
    n += "_s";
    n += std::to_string(seed);
    return n;
  }
};

struct RunResult {
  std::vector<EpochStats> epochs;
  std::string checkpoint;
};

nlohmann::json run_document(const Scenarios& scenarios, const RunSpec& r, const FiguresOptions& o) {
  return figures_run_document(r.moving ? scenarios.moving : scenarios.base, r.num_uavs, r.num_targets, o);
}

sim::Config run_config(const Scenarios& scenarios, const RunSpec& r, const FiguresOptions& o) {
  return sim::parse_config(run_document(scenarios, r, o));
}

// The target count of the moving-target runs: the moving targets section's count, else 100.
int moving_target_count(const Scenarios& scenarios) {
  const nlohmann::json& t = scenarios.moving["targets"];
  return t.contains("count") && t["count"].is_number_integer() ? t["count"].get<int>() : 100;
}

}  // namespace

nlohmann::json figures_run_document(const nlohmann::json& base, int num_uavs, int num_targets,
                                    const FiguresOptions& o) {
  nlohmann::json doc = base;
  doc["uav"]["count"] = num_uavs;
  doc["targets"]["count"] = num_targets;
  // A run of another length keeps the config's schedule in proportion: the epochs at which
  // the comm curriculum ends and the comm bonus starts scale with epochs / train.epochs.
  nlohmann::json& train = doc["train"];
  const int config_epochs =
      train.contains("epochs") && train["epochs"].is_number_integer() ? train["epochs"].get<int>() : 0;
  if (config_epochs > 0 && config_epochs != o.epochs) {
    for (const char* key : {"comm_perfect_epochs", "comm_bonus_start_epoch"}) {
      if (train.contains(key) && train[key].is_number_integer()) {
        train[key] = static_cast<int>(static_cast<int64_t>(train[key].get<int>()) * o.epochs / config_epochs);
      }
    }
  }
  train["epochs"] = o.epochs;
  if (o.episodes_per_epoch > 0) train["episodes_per_epoch"] = o.episodes_per_epoch;
  return doc;
}

nlohmann::json moving_scenario_document(const nlohmann::json& base, const std::string& moving_config_path) {
  const nlohmann::json moving = sim::read_json_file(moving_config_path);
  if (!moving.is_object() || !moving.contains("targets") || !moving["targets"].is_object()) {
    throw sim::ConfigError(moving_config_path +
                           ": targets: expected an object (the moving-target scenario's targets section)");
  }
  nlohmann::json doc = base;
  doc["targets"] = moving["targets"];
  try {
    sim::parse_config(doc);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(moving_config_path + " (its targets on the base scenario): " + e.what());
  }
  return doc;
}

namespace {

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

// Every distinct (M, q, seed) of the figures: Figure 1's and Figure 2's curves share M = 5,
// q = 100; the moving-target runs (Figures 4 and 5) come last.
std::vector<RunSpec> run_specs(const Scenarios& scenarios, const FiguresOptions& o) {
  std::vector<RunSpec> specs;
  auto add = [&](int M, int q, bool moving) {
    for (int s = 1; s <= o.seeds; ++s) {
      RunSpec r{M, q, s, moving};
      bool seen = false;
      for (const auto& x : specs) seen = seen || x.name() == r.name();
      if (!seen) specs.push_back(r);
    }
  };
  for (int q : o.q_values) add(kFigureUavs, q, false);
  for (int M : o.m_values) add(M, 100, false);
  if (!scenarios.moving.is_null()) add(kFigureUavs, moving_target_count(scenarios), true);
  return specs;
}

// One training run: its epochs (`on_epoch` called after each), then its checkpoint and
// log.csv under <out>/runs/<name>.
RunResult train_run(const Scenarios& scenarios, const RunSpec& spec, const FiguresOptions& o,
                    const std::function<void(const EpochStats&)>& on_epoch) {
  RunResult result;
  Trainer trainer(run_config(scenarios, spec, o), static_cast<uint64_t>(spec.seed));
  for (int e = 0; e < o.epochs; ++e) {
    result.epochs.push_back(trainer.run_epoch());
    on_epoch(result.epochs.back());
  }
  const fs::path dir = fs::path(o.out_dir) / "runs" / spec.name();
  fs::create_directories(dir);
  result.checkpoint = (dir / "checkpoint.pt").string();
  trainer.save_checkpoint(result.checkpoint);
  std::ofstream log(dir / "log.csv");
  log << epoch_stats_csv_header() << "\n";
  for (const auto& s : result.epochs) log << epoch_stats_csv_row(s) << "\n";
  return result;
}

// Every run, o.jobs at a time; the first failure is rethrown once all have stopped.
std::vector<RunResult> train_runs(const Scenarios& scenarios, const std::vector<RunSpec>& specs,
                                  const FiguresOptions& o, std::chrono::steady_clock::time_point t0) {
  std::vector<RunResult> results(specs.size());
  std::atomic<size_t> next{0};
  std::mutex io;
  const long total_epochs = static_cast<long>(specs.size()) * o.epochs;
  std::atomic<long> done_epochs{0};
  std::vector<std::string> errors;
  auto worker = [&]() {
    for (size_t i; (i = next++) < specs.size();) {
      const auto progress = [&](const EpochStats& s) {
        const long d = ++done_epochs;
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        char line[256];
        std::snprintf(line, sizeof line,
                      "[%3ld%%] %-12s epoch %3d/%d  coverage %5.1f %%  instant %5.1f %%  reward %9.2f  efficiency "
                      "%5.1f %%  ETA %4.0f s",
                      100 * d / total_epochs, specs[i].name().c_str(), s.epoch, o.epochs, 100 * s.coverage,
                      100 * s.instant_coverage, s.discounted_reward, 100 * s.efficiency,
                      elapsed / d * (total_epochs - d));
        std::lock_guard<std::mutex> lock(io);
        if (o.progress) o.progress(line);
      };
      try {
        results[i] = train_run(scenarios, specs[i], o, progress);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(io);
        errors.push_back(specs[i].name() + ": " + e.what());
      }
    }
  };
  std::vector<std::thread> pool;
  const int jobs = std::max(1, std::min<int>(o.jobs, static_cast<int>(specs.size())));
  for (int j = 0; j < jobs; ++j) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (!errors.empty()) throw std::runtime_error("training run failed: " + errors.front());
  return results;
}

// The finished runs, looked up by (M, q, moving).
struct Runs {
  const std::vector<RunSpec>& specs;
  const std::vector<RunResult>& results;
  // Every seed's run of M UAVs and q targets (on the moving-target scenario with `moving`).
  std::vector<const RunResult*> of(int M, int q, bool moving = false) const {
    std::vector<const RunResult*> out;
    for (size_t i = 0; i < specs.size(); ++i) {
      if (specs[i].num_uavs == M && specs[i].num_targets == q && specs[i].moving == moving) {
        out.push_back(&results[i]);
      }
    }
    return out;
  }
};

// The scripted baselines' levels per scenario name (RunSpec::scenario()).
using ReferenceLevels = std::map<std::string, std::vector<report::ScriptedLevel>>;

// The levels of every scenario a coverage figure draws (Figure 1's q at M = 5, the moving
// one), on the evaluation seeds; each scenario written to <out>/scenarios/<scenario>.json
// and one progress line per scenario.
ReferenceLevels reference_levels(const Scenarios& scenarios, const FiguresOptions& o) {
  std::vector<RunSpec> scenario_specs;
  for (int q : o.q_values) scenario_specs.push_back({kFigureUavs, q, 1, false});
  if (!scenarios.moving.is_null()) scenario_specs.push_back({kFigureUavs, moving_target_count(scenarios), 1, true});
  ReferenceLevels levels;
  fs::create_directories(fs::path(o.out_dir) / "scenarios");
  for (const RunSpec& r : scenario_specs) {
    // The scenario as a file: `isac eval --config <out>/scenarios/<scenario>.json --policy
    // lawnmower --seed 100001 --episodes <eval_episodes>` plays the first seed's episodes.
    const nlohmann::json document = run_document(scenarios, r, o);
    std::ofstream(fs::path(o.out_dir) / "scenarios" / (r.scenario() + ".json")) << document.dump(2) << "\n";
    const sim::Model model = sim::make_model(sim::parse_config(document));
    levels[r.scenario()] = report::scripted_levels(model, kFirstEvalSeed, o.eval_seeds, o.eval_episodes);
    if (!o.progress) continue;
    std::string line = "reference " + r.scenario() + " (coverage / instant coverage, seeds " +
                       std::to_string(kFirstEvalSeed) + ".." +
                       std::to_string(kFirstEvalSeed + static_cast<uint64_t>(o.eval_seeds) - 1) + " x " +
                       std::to_string(o.eval_episodes) + " episodes):";
    for (const auto& l : levels[r.scenario()]) {
      char cell[96];
      std::snprintf(cell, sizeof cell, " %s %.2f %% / %.2f %%", l.policy.c_str(), 100 * l.coverage,
                    100 * l.instant_coverage);
      line += cell;
    }
    o.progress(line);
  }
  return levels;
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

// The moving targets' motion: "random_waypoint, 5-15 m/s, pauses 0-10 s" (or "static") for
// the summary; with `for_title`, "random waypoint 5-15 m/s" (gnuplot's enhanced text would
// set the letter after an underscore as a subscript).
std::string motion_text(const nlohmann::json& moving_scenario, bool for_title = false) {
  const sim::Config c = sim::parse_config(moving_scenario);
  if (c.targets.motion == sim::TargetMotion::kStatic) return "static";
  char text[128];
  if (for_title) {
    std::snprintf(text, sizeof text, "random waypoint %g-%g m/s", c.targets.speed_min_mps, c.targets.speed_max_mps);
  } else {
    std::snprintf(text, sizeof text, "random_waypoint, %g-%g m/s, pauses %g-%g s", c.targets.speed_min_mps,
                  c.targets.speed_max_mps, c.targets.pause_min_s, c.targets.pause_max_s);
  }
  return text;
}

// The figures; their summary entries go to summary["figure1" .. "figure5"] (4 and 5 with a
// moving-target scenario).
void write_figures(const Scenarios& scenarios, const Runs& runs, const ReferenceLevels& levels, const FiguresOptions& o,
                   nlohmann::json& summary) {
  const bool plot = report::gnuplot_available();
  report::Figure coverage =
      empty_figure("fig1_coverage", "Episode coverage vs epoch (M = 5); dashed: scripted baselines",
                   "episode coverage (% of targets sensed at least once)", kEpisodeCoverageMeasure);
  for (int q : o.q_values) {
    coverage.labels.push_back("q");
    coverage.labels.back() += std::to_string(q);
    coverage.bands.push_back(report::band_of(curves_of(runs.of(kFigureUavs, q), &EpochStats::coverage, 100)));
    const RunSpec scenario{kFigureUavs, q, 1, false};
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
  if (scenarios.moving.is_null()) return;
  const RunSpec moving{kFigureUavs, moving_target_count(scenarios), 1, true};
  const auto moving_runs = runs.of(moving.num_uavs, moving.num_targets, true);
  const std::string where = " vs epoch (M = " + std::to_string(moving.num_uavs) +
                            ", q = " + std::to_string(moving.num_targets) + "; " + motion_text(scenarios.moving, true) +
                            ")";
  report::Figure moving_coverage =
      empty_figure("fig4_moving_coverage", "Moving targets: episode coverage" + where,
                   "episode coverage (% of targets sensed at least once)", kEpisodeCoverageMeasure);
  report::Figure moving_instant =
      empty_figure("fig5_moving_instant_coverage", "Moving targets: instant coverage" + where,
                   "instant coverage (% sensed per step, averaged)", kInstantCoverageMeasure);
  moving_coverage.labels = moving_instant.labels = {"moving"};
  moving_coverage.bands.push_back(report::band_of(curves_of(moving_runs, &EpochStats::coverage, 100)));
  moving_instant.bands.push_back(report::band_of(curves_of(moving_runs, &EpochStats::instant_coverage, 100)));
  add_references(moving_coverage, "moving", 0, levels.at(moving.scenario()), &report::ScriptedLevel::coverage);
  add_references(moving_instant, "moving", 0, levels.at(moving.scenario()), &report::ScriptedLevel::instant_coverage);
  summary["figure4"] = report::write_figure(o.out_dir, moving_coverage, plot);
  summary["figure5"] = report::write_figure(o.out_dir, moving_instant, plot);
  summary["moving"] = {{"config", o.moving_config_path},
                       {"scenario", moving.scenario()},
                       {"motion", motion_text(scenarios.moving)},
                       {"coverage", summary["figure4"]["curves"]["moving"]},
                       {"instant_coverage", summary["figure5"]["curves"]["moving"]}};
}

// summary["reference_levels"]: the evaluation seeds and, per scenario and baseline, both
// coverage measures (fractions in [0, 1]).
nlohmann::json reference_levels_json(const ReferenceLevels& levels, const FiguresOptions& o) {
  nlohmann::json scenarios = nlohmann::json::object();
  for (const auto& [scenario, rows] : levels) {
    for (const auto& l : rows) {
      scenarios[scenario][l.policy] = {{"coverage", l.coverage}, {"instant_coverage", l.instant_coverage}};
    }
  }
  return {{"first_seed", kFirstEvalSeed},
          {"seeds", o.eval_seeds},
          {"episodes_per_seed", o.eval_episodes},
          {"scenarios", scenarios}};
}

// The comparison on one scenario (`spec`'s M and q, static or moving): every trained seed's
// policy (with each ablation) and the scripted baselines, evaluated on unseen seeds;
// <stem>.csv/.md under the heading `heading`, and summary[stem].
void write_comparison(const Scenarios& scenarios, const Runs& runs, const RunSpec& spec, const std::string& stem,
                      const std::string& heading, const FiguresOptions& o, nlohmann::json& summary) {
  const auto paper_runs = runs.of(spec.num_uavs, spec.num_targets, spec.moving);
  if (paper_runs.empty()) return;
  const sim::Model model = sim::make_model(run_config(scenarios, spec, o));
  std::vector<policy::Policy> policies;
  for (const auto* r : paper_runs) policies.push_back(policy::Policy::load(r->checkpoint));
  // Every trained policy's episodes of one seed.
  auto marl = [&](policy::CommMode comm, policy::PowerMode power) {
    return [&, comm, power](uint64_t seed) {
      std::vector<sim::EpisodeResult> all;
      for (const auto& p : policies) {
        const auto r = policy::run_policy_episodes(model, p, comm, power, o.eval_episodes, seed);
        all.insert(all.end(), r.begin(), r.end());
      }
      return all;
    };
  };
  using policy::CommMode;
  using policy::PowerMode;
  const std::pair<const char*, std::pair<CommMode, PowerMode>> variants[] = {
      {"MARL (channel, learned power)", {CommMode::kChannel, PowerMode::kLearned}},
      {"MARL, no communication", {CommMode::kNone, PowerMode::kLearned}},
      {"MARL, perfect communication", {CommMode::kPerfect, PowerMode::kLearned}},
      {"MARL, maximum power", {CommMode::kChannel, PowerMode::kMax}},
  };
  std::vector<report::ComparisonRow> table;
  for (const auto& [name, modes] : variants) {
    table.push_back(report::evaluate_row(name, kFirstEvalSeed, o.eval_seeds, marl(modes.first, modes.second)));
  }
  for (auto& row : report::scripted_rows(model, kFirstEvalSeed, o.eval_seeds, o.eval_episodes)) {
    table.push_back(std::move(row));
  }
  std::ofstream(o.out_dir + "/" + stem + ".csv") << report::comparison_csv(table);
  std::ofstream(o.out_dir + "/" + stem + ".md") << report::comparison_markdown(table, heading);
  summary[stem] = report::comparison_json(table);
  summary["eval"] = {{"seeds", o.eval_seeds},
                     {"episodes_per_seed", o.eval_episodes},
                     {"first_seed", kFirstEvalSeed},
                     {"policies", paper_runs.size()}};
}

}  // namespace

nlohmann::json run_figures(const FiguresOptions& o) {
  if (o.epochs < 1) throw sim::ConfigError("epochs = " + std::to_string(o.epochs) + ": expected at least 1");
  if (o.seeds < 1) throw sim::ConfigError("seeds = " + std::to_string(o.seeds) + ": expected at least 1");
  if (o.eval_seeds < 1) {
    throw sim::ConfigError("eval_seeds = " + std::to_string(o.eval_seeds) + ": expected at least 1");
  }
  if (o.eval_episodes < 1) {
    throw sim::ConfigError("eval_episodes = " + std::to_string(o.eval_episodes) + ": expected at least 1");
  }
  Scenarios scenarios;
  scenarios.base = sim::read_json_file(o.config_path);
  // The scenarios and every run's train section are validated before any work; errors name the file.
  try {
    sim::parse_config(scenarios.base);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(o.config_path + ": " + e.what());
  }
  if (!o.moving_config_path.empty()) {
    scenarios.moving = moving_scenario_document(scenarios.base, o.moving_config_path);
  }
  const std::vector<RunSpec> specs = run_specs(scenarios, o);
  for (const auto& r : specs) {
    try {
      parse_train_config(run_config(scenarios, r, o));
    } catch (const sim::ConfigError& e) {
      throw sim::ConfigError((r.moving ? o.moving_config_path + " on " : std::string()) + o.config_path + " (run " +
                             r.name() + "): " + e.what());
    }
  }
  fs::create_directories(fs::path(o.out_dir) / "runs");
  const auto t0 = std::chrono::steady_clock::now();
  const ReferenceLevels levels = reference_levels(scenarios, o);
  const std::vector<RunResult> results = train_runs(scenarios, specs, o, t0);
  const Runs runs{specs, results};
  nlohmann::json summary = {{"epochs", o.epochs},
                            {"seeds", o.seeds},
                            {"band", "mean over training seeds, band min-max over seeds"},
                            {"reference_levels", reference_levels_json(levels, o)}};
  write_figures(scenarios, runs, levels, o, summary);
  write_comparison(scenarios, runs, {kFigureUavs, 100, 1, false}, "comparison", "M = 5, q = 100", o, summary);
  if (!scenarios.moving.is_null()) {
    const RunSpec moving{kFigureUavs, moving_target_count(scenarios), 1, true};
    write_comparison(scenarios, runs, moving, "comparison_moving",
                     "moving targets, M = 5, q = " + std::to_string(moving.num_targets), o, summary);
  }
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";
  return summary;
}

}  // namespace isac::train
