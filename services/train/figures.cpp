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

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw sim::ConfigError(path + ": cannot open config file");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw sim::ConfigError(path + ": malformed JSON: " + e.what());
  }
}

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

}  // namespace

nlohmann::json run_figures(const FiguresOptions& o) {
  if (o.epochs < 1) throw sim::ConfigError("--epochs must be >= 1");
  if (o.seeds < 1) throw sim::ConfigError("--seeds must be >= 1");
  fs::create_directories(fs::path(o.out_dir) / "runs");
  const nlohmann::json base = read_json(o.config_path);
  sim::parse_config(base);  // fail early on a bad scenario

  // Every distinct (M, q, seed): Figure 1's and Figure 2's curves share M = 5, q = 100.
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
  // Validate every run's scenario and train section before any work; errors name the file.
  for (const auto& r : specs) {
    try {
      parse_train_config(run_config(base, r, o));
    } catch (const sim::ConfigError& e) {
      throw sim::ConfigError(o.config_path + " (" + r.name() + "): " + e.what());
    }
  }

  std::vector<RunResult> results(specs.size());
  std::atomic<size_t> next{0};
  std::mutex io;
  const auto t0 = std::chrono::steady_clock::now();
  const long total_epochs = static_cast<long>(specs.size()) * o.epochs;
  std::atomic<long> done_epochs{0};
  std::vector<std::string> errors;
  auto worker = [&]() {
    for (size_t i; (i = next++) < specs.size();) {
      try {
        const sim::Config cfg = run_config(base, specs[i], o);
        Trainer trainer(cfg, static_cast<uint64_t>(specs[i].seed));
        for (int e = 0; e < o.epochs; ++e) {
          results[i].epochs.push_back(trainer.run_epoch());
          const long d = ++done_epochs;
          const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const EpochStats& s = results[i].epochs.back();
          char line[256];
          std::snprintf(
              line, sizeof line,
              "[%3ld%%] %-12s epoch %3d/%d  coverage %5.1f %%  reward %9.2f  efficiency %5.1f %%  ETA %4.0f s",
              100 * d / total_epochs, specs[i].name().c_str(), s.epoch, o.epochs, 100 * s.coverage, s.discounted_reward,
              100 * s.efficiency, elapsed / d * (total_epochs - d));
          std::lock_guard<std::mutex> lock(io);
          if (o.progress) o.progress(line);
        }
        const fs::path dir = fs::path(o.out_dir) / "runs" / specs[i].name();
        fs::create_directories(dir);
        results[i].checkpoint = (dir / "checkpoint.pt").string();
        trainer.save_checkpoint(results[i].checkpoint);
        std::ofstream log(dir / "log.csv");
        log << epoch_stats_csv_header() << "\n";
        for (const auto& s : results[i].epochs) log << epoch_stats_csv_row(s) << "\n";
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

  auto runs_of = [&](int M, int q) {
    std::vector<const RunResult*> out;
    for (size_t i = 0; i < specs.size(); ++i)
      if (specs[i].num_uavs == M && specs[i].num_targets == q) out.push_back(&results[i]);
    return out;
  };
  nlohmann::json summary = {{"epochs", o.epochs}, {"seeds", o.seeds}};
  const bool plot = report::gnuplot_available();
  {
    report::Figure f{"fig1_coverage", "Targets covered vs epoch (M = 5)", "coverage (%)", {}, {}};
    for (int q : o.q_values) {
      f.labels.push_back("q");
      f.labels.back() += std::to_string(q);
      f.bands.push_back(report::band_of(curves_of(runs_of(5, q), &EpochStats::coverage, 100)));
    }
    summary["figure1"] = report::write_figure(o.out_dir, f, plot);
  }
  {
    report::Figure reward{
        "fig2_reward", "Discounted cumulative reward vs epoch (q = 100)", "discounted reward", {}, {}};
    report::Figure efficiency{
        "fig3_efficiency", "Messages decoded (SINR >= Gamma_2) vs epoch (q = 100)", "efficiency (%)", {}, {}};
    for (int M : o.m_values) {
      reward.labels.push_back("M");
      reward.labels.back() += std::to_string(M);
      reward.bands.push_back(report::band_of(curves_of(runs_of(M, 100), &EpochStats::discounted_reward, 1)));
      efficiency.bands.push_back(report::band_of(curves_of(runs_of(M, 100), &EpochStats::efficiency, 100)));
    }
    efficiency.labels = reward.labels;
    summary["figure2"] = report::write_figure(o.out_dir, reward, plot);
    summary["figure3"] = report::write_figure(o.out_dir, efficiency, plot);
  }

  // Comparison at M = 5, q = 100: every trained seed's policy, evaluated on unseen seeds.
  const auto paper_runs = runs_of(5, 100);
  if (!paper_runs.empty()) {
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
  summary["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ofstream(o.out_dir + "/summary.json") << summary.dump(2) << "\n";
  return summary;
}

}  // namespace isac::train
