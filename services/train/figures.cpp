// Torch-free orchestration of `isac figures`: the training runs in worker threads through
// train::Trainer and the trained policies' evaluation episodes; the figures, the baselines
// and the comparison table come from isac_report.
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
constexpr uint64_t kFirstEvalSeed = 100001;

struct RunSpec {
  int num_uavs = 5, num_targets = 100, seed = 1;
  std::string name() const {
    std::string n = "M";  // appended piecewise: GCC 12 warns (-Wrestrict) on "M" + std::to_string(..)
    n += std::to_string(num_uavs);
    n += "_q";
    n += std::to_string(num_targets);
    n += "_s";
    n += std::to_string(seed);
    return n;
  }
};

struct RunResult {
  std::vector<EpochStats> epochs;
  std::string checkpoint;
};

sim::Config run_config(const nlohmann::json& base, const RunSpec& r, const FiguresOptions& o) {
  return sim::parse_config(figures_run_document(base, r.num_uavs, r.num_targets, o));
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

// Every distinct (M, q, seed) of the figures: Figure 1's and Figure 2's curves share M = 5, q = 100.
std::vector<RunSpec> run_specs(const FiguresOptions& o) {
  std::vector<RunSpec> specs;
  auto add = [&](int M, int q) {
    for (int s = 1; s <= o.seeds; ++s) {
      RunSpec r{M, q, s};
      bool seen = false;
      for (const auto& x : specs) seen = seen || x.name() == r.name();
      if (!seen) specs.push_back(r);
    }
  };
  for (int q : o.q_values) add(5, q);
  for (int M : o.m_values) add(M, 100);
  return specs;
}

// One training run: its epochs (`on_epoch` called after each), then its checkpoint and
// log.csv under <out>/runs/<name>.
RunResult train_run(const nlohmann::json& base, const RunSpec& spec, const FiguresOptions& o,
                    const std::function<void(const EpochStats&)>& on_epoch) {
  RunResult result;
  Trainer trainer(run_config(base, spec, o), static_cast<uint64_t>(spec.seed));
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
std::vector<RunResult> train_runs(const nlohmann::json& base, const std::vector<RunSpec>& specs,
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
                      "[%3ld%%] %-12s epoch %3d/%d  coverage %5.1f %%  reward %9.2f  efficiency %5.1f %%  ETA %4.0f s",
                      100 * d / total_epochs, specs[i].name().c_str(), s.epoch, o.epochs, 100 * s.coverage,
                      s.discounted_reward, 100 * s.efficiency, elapsed / d * (total_epochs - d));
        std::lock_guard<std::mutex> lock(io);
        if (o.progress) o.progress(line);
      };
      try {
        results[i] = train_run(base, specs[i], o, progress);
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

// The finished runs, looked up by (M, q).
struct Runs {
  const std::vector<RunSpec>& specs;
  const std::vector<RunResult>& results;
  // Every seed's run of M UAVs and q targets.
  std::vector<const RunResult*> of(int M, int q) const {
    std::vector<const RunResult*> out;
    for (size_t i = 0; i < specs.size(); ++i) {
      if (specs[i].num_uavs == M && specs[i].num_targets == q) out.push_back(&results[i]);
    }
    return out;
  }
};

// The three figures; their summary entries go to summary["figure1" .. "figure3"].
void write_figures(const Runs& runs, const FiguresOptions& o, nlohmann::json& summary) {
  const bool plot = report::gnuplot_available();
  report::Figure coverage{"fig1_coverage", "Targets covered vs epoch (M = 5)", "coverage (%)", {}, {}};
  for (int q : o.q_values) {
    coverage.labels.push_back("q");
    coverage.labels.back() += std::to_string(q);
    coverage.bands.push_back(report::band_of(curves_of(runs.of(5, q), &EpochStats::coverage, 100)));
  }
  summary["figure1"] = report::write_figure(o.out_dir, coverage, plot);
  report::Figure reward{"fig2_reward", "Discounted cumulative reward vs epoch (q = 100)", "discounted reward", {}, {}};
  report::Figure efficiency{
      "fig3_efficiency", "Messages decoded (SINR >= Gamma_2) vs epoch (q = 100)", "efficiency (%)", {}, {}};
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

// The comparison at M = 5, q = 100: every trained seed's policy (with each ablation) and
// the scripted baselines, evaluated on unseen seeds; comparison.csv/.md and the summary.
void write_comparison(const nlohmann::json& base, const Runs& runs, const FiguresOptions& o, nlohmann::json& summary) {
  const auto paper_runs = runs.of(5, 100);
  if (paper_runs.empty()) return;
  const sim::Model model = sim::make_model(run_config(base, {5, 100, 1}, o));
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
  std::ofstream(o.out_dir + "/comparison.csv") << report::comparison_csv(table);
  std::ofstream(o.out_dir + "/comparison.md") << report::comparison_markdown(table, "M = 5, q = 100");
  summary["comparison"] = report::comparison_json(table);
  summary["eval"] = {{"seeds", o.eval_seeds},
                     {"episodes_per_seed", o.eval_episodes},
                     {"first_seed", kFirstEvalSeed},
                     {"policies", paper_runs.size()}};
}

}  // namespace

nlohmann::json run_figures(const FiguresOptions& o) {
  if (o.epochs < 1) throw sim::ConfigError("epochs = " + std::to_string(o.epochs) + ": expected at least 1");
  if (o.seeds < 1) throw sim::ConfigError("seeds = " + std::to_string(o.seeds) + ": expected at least 1");
  fs::create_directories(fs::path(o.out_dir) / "runs");
  const nlohmann::json base = sim::read_json_file(o.config_path);
  const std::vector<RunSpec> specs = run_specs(o);
  // The scenario and every run's train section are validated before any work; errors name the file.
  try {
    sim::parse_config(base);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(o.config_path + ": " + e.what());
  }
  for (const auto& r : specs) {
    try {
      parse_train_config(run_config(base, r, o));
    } catch (const sim::ConfigError& e) {
      throw sim::ConfigError(o.config_path + " (run " + r.name() + "): " + e.what());
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<RunResult> results = train_runs(base, specs, o, t0);
  const Runs runs{specs, results};
  nlohmann::json summary = {{"epochs", o.epochs}, {"seeds", o.seeds}};
  write_figures(runs, o, summary);
  write_comparison(base, runs, o, summary);
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";
  return summary;
}

}  // namespace isac::train
