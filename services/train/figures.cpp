// Torch-free orchestration of `isac figures`: the training runs (base scenario and the moving,
// clustered and corridor targets scenarios, as --only selects) in worker threads through
// train::Trainer and the trained policies' evaluation episodes; the figures
// (figures_scenarios.cpp), the baselines' reference levels and the comparison tables come from
// isac_report.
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
#include <stdexcept>
#include <thread>

#include "agents/policy/policy.hpp"
#include "services/report/comparison.hpp"
#include "services/report/figure.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/json_reader.hpp"
#include "services/train/figures_runs.hpp"
#include "services/train/trainer.hpp"

namespace isac::train {

namespace fs = std::filesystem;
using namespace figures_detail;

namespace {

nlohmann::json run_document(const Scenarios& scenarios, const RunSpec& r, const FiguresOptions& o) {
  return figures_run_document(scenarios.of(r.kind), r.num_uavs, r.num_targets, o);
}

sim::Config run_config(const Scenarios& scenarios, const RunSpec& r, const FiguresOptions& o) {
  return sim::parse_config(run_document(scenarios, r, o));
}

// The runs on targets scenario `info`: M = 5, q = its targets section's count, seed 1.
RunSpec targets_spec(const Scenarios& scenarios, const TargetsScenarioInfo& info) {
  return {kFigureUavs, scenarios.target_count(info.kind), 1, info.kind};
}

}  // namespace

FiguresGroups figures_groups_from_list(const std::string& list) {
  const std::string allowed = "expected a comma list of paper, moving, clusters, corridors";
  FiguresGroups groups{false, false, false, false};
  size_t begin = 0;
  while (true) {
    const size_t end = list.find(',', begin);
    const std::string name = list.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    bool FiguresGroups::*group = name == "paper"       ? &FiguresGroups::paper
                                 : name == "moving"    ? &FiguresGroups::moving
                                 : name == "clusters"  ? &FiguresGroups::clusters
                                 : name == "corridors" ? &FiguresGroups::corridors
                                                       : nullptr;
    if (!group) throw std::invalid_argument("unknown group \"" + name + "\" in \"" + list + "\": " + allowed);
    groups.*group = true;
    if (end == std::string::npos) return groups;
    begin = end + 1;
  }
}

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

nlohmann::json targets_scenario_document(const nlohmann::json& base, const std::string& targets_config_path,
                                         const std::string& what) {
  const nlohmann::json targets = sim::read_json_file(targets_config_path);
  if (!targets.is_object() || !targets.contains("targets") || !targets["targets"].is_object()) {
    throw sim::ConfigError(targets_config_path + ": targets: expected an object (" + what + "'s targets section)");
  }
  nlohmann::json doc = base;
  doc["targets"] = targets["targets"];
  try {
    sim::parse_config(doc);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(targets_config_path + " (its targets on the base scenario): " + e.what());
  }
  return doc;
}

nlohmann::json moving_scenario_document(const nlohmann::json& base, const std::string& moving_config_path) {
  return targets_scenario_document(base, moving_config_path, "the moving-target scenario");
}

namespace {

// Every distinct (M, q, seed) of the figures: with the paper group, Figure 1's and Figure 2's
// curves (sharing M = 5, q = 100); then the targets scenarios' runs (moving, clusters, corridors).
std::vector<RunSpec> run_specs(const Scenarios& scenarios, const FiguresOptions& o) {
  std::vector<RunSpec> specs;
  auto add = [&](int M, int q, TargetsScenario kind) {
    for (int s = 1; s <= o.seeds; ++s) {
      RunSpec r{M, q, s, kind};
      bool seen = false;
      for (const auto& x : specs) seen = seen || x.name() == r.name();
      if (!seen) specs.push_back(r);
    }
  };
  if (o.groups.paper) {
    for (int q : o.q_values) add(kFigureUavs, q, TargetsScenario::kBase);
    for (int M : o.m_values) add(M, 100, TargetsScenario::kBase);
  }
  for (const auto& info : targets_scenarios()) {
    if (scenarios.has(info.kind)) add(kFigureUavs, scenarios.target_count(info.kind), info.kind);
  }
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

// The levels of every scenario a coverage figure draws (Figure 1's q at M = 5 with the paper
// group, each targets scenario that runs), on the evaluation seeds; each scenario written to
// <out>/scenarios/<scenario>.json and one progress line per scenario.
ReferenceLevels reference_levels(const Scenarios& scenarios, const FiguresOptions& o) {
  std::vector<RunSpec> scenario_specs;
  if (o.groups.paper) {
    for (int q : o.q_values) scenario_specs.push_back({kFigureUavs, q, 1, TargetsScenario::kBase});
  }
  for (const auto& info : targets_scenarios()) {
    if (scenarios.has(info.kind)) scenario_specs.push_back(targets_spec(scenarios, info));
  }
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

// The comparison on one scenario (`spec`'s M, q and scenario): every trained seed's
// policy (with each ablation) and the scripted baselines, evaluated on unseen seeds;
// <stem>.csv/.md under the heading `heading`, and summary[stem].
void write_comparison(const Scenarios& scenarios, const Runs& runs, const RunSpec& spec, const std::string& stem,
                      const std::string& heading, const FiguresOptions& o, nlohmann::json& summary) {
  const auto paper_runs = runs.of(spec.num_uavs, spec.num_targets, spec.kind);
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

// The scenarios of `o` (base, and each targets scenario selected with a config file), read
// and validated; errors name the file.
Scenarios read_scenarios(const FiguresOptions& o) {
  Scenarios scenarios;
  scenarios.base = sim::read_json_file(o.config_path);
  try {
    sim::parse_config(scenarios.base);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(o.config_path + ": " + e.what());
  }
  for (const auto& info : targets_scenarios()) {
    const std::string& path = o.*info.config_path;
    if (o.groups.*info.group && !path.empty()) {
      scenarios.targets[info.kind] = targets_scenario_document(scenarios.base, path, info.what);
    }
  }
  return scenarios;
}

// Every run's train section, validated before any work; errors name the file(s) and the run.
void check_runs(const Scenarios& scenarios, const std::vector<RunSpec>& specs, const FiguresOptions& o) {
  for (const auto& r : specs) {
    try {
      parse_train_config(run_config(scenarios, r, o));
    } catch (const sim::ConfigError& e) {
      const std::string on =
          r.kind == TargetsScenario::kBase ? std::string() : o.*targets_scenario(r.kind).config_path + " on ";
      throw sim::ConfigError(on + o.config_path + " (run " + r.name() + "): " + e.what());
    }
  }
}

// Throws sim::ConfigError when a count option is below 1.
void check_counts(const FiguresOptions& o) {
  const std::pair<const char*, int> counts[] = {
      {"epochs", o.epochs}, {"seeds", o.seeds}, {"eval_seeds", o.eval_seeds}, {"eval_episodes", o.eval_episodes}};
  for (const auto& [name, value] : counts) {
    if (value < 1) throw sim::ConfigError(std::string(name) + " = " + std::to_string(value) + ": expected at least 1");
  }
}

}  // namespace

nlohmann::json run_figures(const FiguresOptions& o) {
  check_counts(o);
  const Scenarios scenarios = read_scenarios(o);
  const std::vector<RunSpec> specs = run_specs(scenarios, o);
  if (specs.empty()) {
    throw sim::ConfigError("nothing to run: the selected groups have no runs (a targets group needs its config file)");
  }
  check_runs(scenarios, specs, o);
  fs::create_directories(fs::path(o.out_dir) / "runs");
  const auto t0 = std::chrono::steady_clock::now();
  const ReferenceLevels levels = reference_levels(scenarios, o);
  const std::vector<RunResult> results = train_runs(scenarios, specs, o, t0);
  const Runs runs{specs, results};
  nlohmann::json summary = {{"epochs", o.epochs},
                            {"seeds", o.seeds},
                            {"band", "mean over training seeds, band min-max over seeds"},
                            {"reference_levels", reference_levels_json(levels, o)}};
  const bool plot = report::gnuplot_available();
  if (o.groups.paper) {
    write_paper_figures(runs, levels, o, plot, summary);
    write_comparison(scenarios, runs, {kFigureUavs, 100, 1, TargetsScenario::kBase}, "comparison", "M = 5, q = 100", o,
                     summary);
  }
  for (const auto& info : targets_scenarios()) {
    if (!scenarios.has(info.kind)) continue;
    write_targets_figures(scenarios, info, runs, levels, o, plot, summary);
    const RunSpec spec = targets_spec(scenarios, info);
    write_comparison(scenarios, runs, spec, info.comparison_stem,
                     std::string(info.heading) + ", M = 5, q = " + std::to_string(spec.num_targets), o, summary);
  }
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";
  return summary;
}

}  // namespace isac::train
