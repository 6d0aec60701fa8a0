// Torch-free orchestration of `isac figures`: training runs in worker threads through
// train::Trainer, evaluations through policy::run_policy_episodes and the scripted runner.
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
#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"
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

// One curve: per epoch, mean / min / max over seeds of a statistic.
struct Band {
  std::vector<double> mean, min, max;
};

Band band_of(const std::vector<const RunResult*>& runs, double EpochStats::*field, double scale) {
  Band b;
  if (runs.empty()) return b;
  size_t epochs = runs.front()->epochs.size();
  for (const auto* r : runs) epochs = std::min(epochs, r->epochs.size());
  for (size_t e = 0; e < epochs; ++e) {
    double sum = 0, lo = 1e300, hi = -1e300;
    for (const auto* r : runs) {
      const double v = r->epochs[e].*field * scale;
      sum += v;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    b.mean.push_back(sum / runs.size());
    b.min.push_back(lo);
    b.max.push_back(hi);
  }
  return b;
}

void write_band_csv(const std::string& path, const std::vector<std::string>& labels, const std::vector<Band>& bands) {
  std::ofstream out(path);
  out << "epoch";
  for (const auto& l : labels) out << "," << l << "_mean," << l << "_min," << l << "_max";
  out << "\n";
  size_t epochs = 0;
  for (const auto& b : bands) epochs = std::max(epochs, b.mean.size());
  for (size_t e = 0; e < epochs; ++e) {
    out << e + 1;
    for (const auto& b : bands) {
      if (e < b.mean.size()) {
        out << "," << b.mean[e] << "," << b.min[e] << "," << b.max[e];
      } else {
        out << ",,,";
      }
    }
    out << "\n";
  }
}

// Writes a gnuplot script drawing each label's mean with its min-max band, and runs it.
bool plot(const std::string& dir, const std::string& stem, const std::string& title, const std::string& ylabel,
          const std::vector<std::string>& labels) {
  const std::string script = dir + "/" + stem + ".gp";
  {
    std::ofstream g(script);
    g << "set terminal pngcairo size 900,600 font 'Sans,11'\n"
      << "set output '" << stem << ".png'\n"
      << "set datafile separator ','\n"
      << "set title '" << title << "'\nset xlabel 'epoch'\nset ylabel '" << ylabel << "'\n"
      << "set key outside right\nset grid\nset style fill transparent solid 0.18 noborder\n"
      << "plot ";
    for (size_t i = 0; i < labels.size(); ++i) {
      const size_t c = 2 + 3 * i;
      g << (i ? ", " : "") << "'" << stem << ".csv' every ::1 using 1:" << c + 1 << ":" << c + 2
        << " with filledcurves lc " << i + 1 << " notitle, '" << stem << ".csv' every ::1 using 1:" << c
        << " with lines lw 2 lc " << i + 1 << " title '" << labels[i] << "'";
    }
    g << "\n";
  }
  const std::string cmd = "cd '" + dir + "' && gnuplot '" + stem + ".gp' 2>/dev/null";
  return std::system(cmd.c_str()) == 0;
}

struct TableRow {
  std::string name;
  sim::MeanStd coverage, efficiency, reward;
};

// Per evaluation seed, the mean over its episodes; then mean and std over seeds.
template <typename Play>
TableRow evaluate(const std::string& name, int eval_seeds, Play play) {
  std::vector<double> cov, eff, rew;
  for (int s = 0; s < eval_seeds; ++s) {
    const auto results = play(kFirstEvalSeed + s);
    std::vector<double> c, f, r;
    for (const auto& e : results) {
      c.push_back(e.coverage);
      f.push_back(e.efficiency);
      r.push_back(e.discounted_reward);
    }
    cov.push_back(sim::mean_std(c).mean);
    eff.push_back(sim::mean_std(f).mean);
    rew.push_back(sim::mean_std(r).mean);
  }
  return {name, sim::mean_std(cov), sim::mean_std(eff), sim::mean_std(rew)};
}

}  // namespace

nlohmann::json run_figures(const FiguresOptions& o) {
  if (o.epochs < 1) throw sim::ConfigError("--epochs must be >= 1");
  if (o.seeds < 1) throw sim::ConfigError("--seeds must be >= 1");
  fs::create_directories(fs::path(o.out_dir) / "runs");
  const nlohmann::json base = sim::read_json_file(o.config_path);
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
  for (const auto& r : specs) run_config(base, r, o);  // validate all before any work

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
  const bool have_gnuplot = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
  auto figure = [&](const std::string& stem, const std::string& title, const std::string& ylabel,
                    const std::vector<std::string>& labels, const std::vector<Band>& bands, const char* key) {
    write_band_csv(o.out_dir + "/" + stem + ".csv", labels, bands);
    const bool png = have_gnuplot && plot(o.out_dir, stem, title, ylabel, labels);
    nlohmann::json finals = nlohmann::json::object();
    for (size_t i = 0; i < labels.size(); ++i) {
      if (bands[i].mean.empty()) continue;
      finals[labels[i]] = {{"final_mean", bands[i].mean.back()},
                           {"final_min", bands[i].min.back()},
                           {"final_max", bands[i].max.back()},
                           {"best_mean", *std::max_element(bands[i].mean.begin(), bands[i].mean.end())}};
    }
    summary[key] = {{"csv", stem + ".csv"}, {"png", png ? stem + ".png" : ""}, {"curves", finals}};
  };
  {
    std::vector<std::string> labels;
    std::vector<Band> bands;
    for (int q : o.q_values) {
      labels.push_back("q");
      labels.back() += std::to_string(q);
      bands.push_back(band_of(runs_of(5, q), &EpochStats::coverage, 100));
    }
    figure("fig1_coverage", "Targets covered vs epoch (M = 5)", "coverage (%)", labels, bands, "figure1");
  }
  {
    std::vector<std::string> labels;
    std::vector<Band> bands;
    for (int M : o.m_values) {
      labels.push_back("M");
      labels.back() += std::to_string(M);
      bands.push_back(band_of(runs_of(M, 100), &EpochStats::discounted_reward, 1));
    }
    figure("fig2_reward", "Discounted cumulative reward vs epoch (q = 100)", "discounted reward", labels, bands,
           "figure2");
    std::vector<Band> eff;
    for (int M : o.m_values) eff.push_back(band_of(runs_of(M, 100), &EpochStats::efficiency, 100));
    figure("fig3_efficiency", "Messages decoded (SINR >= Gamma_2) vs epoch (q = 100)", "efficiency (%)", labels, eff,
           "figure3");
  }

  // Comparison at M = 5, q = 100: every trained seed's policy, evaluated on unseen seeds.
  std::vector<TableRow> table;
  const auto paper_runs = runs_of(5, 100);
  if (!paper_runs.empty()) {
    const sim::Model model = sim::make_model(run_config(base, {5, 100, 1}, o));
    std::vector<policy::Policy> policies;
    for (const auto* r : paper_runs) policies.push_back(policy::Policy::load(r->checkpoint));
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
    table.push_back(
        evaluate("MARL (channel, learned power)", o.eval_seeds, marl(CommMode::kChannel, PowerMode::kLearned)));
    table.push_back(evaluate("MARL, no communication", o.eval_seeds, marl(CommMode::kNone, PowerMode::kLearned)));
    table.push_back(
        evaluate("MARL, perfect communication", o.eval_seeds, marl(CommMode::kPerfect, PowerMode::kLearned)));
    table.push_back(evaluate("MARL, maximum power", o.eval_seeds, marl(CommMode::kChannel, PowerMode::kMax)));
    for (const std::string& name : scripted::scripted_policy_names()) {
      table.push_back(evaluate(name, o.eval_seeds, [&, name](uint64_t seed) {
        return scripted::run_scripted_episodes(model, name, o.eval_episodes, seed);
      }));
    }
    std::ofstream csv(o.out_dir + "/comparison.csv");
    std::ofstream md(o.out_dir + "/comparison.md");
    csv << "policy,coverage_mean,coverage_std,efficiency_mean,efficiency_std,discounted_reward_mean,"
           "discounted_reward_std\n";
    md << "| policy (M = 5, q = 100) | coverage % | efficiency % | discounted reward |\n|---|---|---|---|\n";
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& r : table) {
      csv << '"' << r.name << "\"," << r.coverage.mean << "," << r.coverage.std << "," << r.efficiency.mean << ","
          << r.efficiency.std << "," << r.reward.mean << "," << r.reward.std << "\n";
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %.1f ± %.1f | %.1f ± %.1f | %.1f ± %.1f |\n", r.name.c_str(),
                    100 * r.coverage.mean, 100 * r.coverage.std, 100 * r.efficiency.mean, 100 * r.efficiency.std,
                    r.reward.mean, r.reward.std);
      md << line;
      rows.push_back({{"policy", r.name},
                      {"coverage_mean", r.coverage.mean},
                      {"coverage_std", r.coverage.std},
                      {"efficiency_mean", r.efficiency.mean},
                      {"efficiency_std", r.efficiency.std},
                      {"discounted_reward_mean", r.reward.mean},
                      {"discounted_reward_std", r.reward.std}});
    }
    summary["comparison"] = rows;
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
