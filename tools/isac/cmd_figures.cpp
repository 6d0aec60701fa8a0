// isac figures: reproduces the paper's three figures, adds the coverage figures of the
// moving-target (--moving-config, default config/moving.json), clustered-target
// (--clusters-config, config/clusters.json) and corridor-target (--corridors-config,
// config/corridors.json) scenarios and the comparison tables; --only picks the groups (the
// runs in services/train/figures.hpp, the figures and the tables from services/report).
// Built only with LibTorch.
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>

#include "agents/policy/process_settings.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/train/figures.hpp"
#include "services/train/trainer.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

namespace {

// The files a finished run wrote, from its summary: "summary.json, fig1_coverage, ...".
std::string written_files(const nlohmann::json& summary) {
  std::string figures, tables;
  for (const auto& [key, value] : summary.items()) {
    if (key.rfind("figure", 0) == 0 && value.contains("csv")) {
      const std::string csv = value["csv"].get<std::string>();
      figures += ", " + csv.substr(0, csv.size() - 4);
    } else if (key.rfind("comparison", 0) == 0) {
      tables += ", " + key + ".md";
    }
  }
  return "summary.json" + figures + tables;
}

}  // namespace

int run_figures(int argc, char** argv, int first) {
  Args args(argc, argv, first,
            {"--out", "--config", "--moving-config", "--clusters-config", "--corridors-config", "--only", "--epochs",
             "--seeds", "--episodes-per-epoch", "--eval-seeds", "--eval-episodes", "--jobs"},
            {"--quick"});
  train::FiguresOptions o;
  o.out_dir = args.text("--out");
  o.config_path = args.text_or("--config", default_config_path());
  o.moving_config_path = args.text_or("--moving-config", config_dir() + "/moving.json");
  o.clusters_config_path = args.text_or("--clusters-config", config_dir() + "/clusters.json");
  o.corridors_config_path = args.text_or("--corridors-config", config_dir() + "/corridors.json");
  try {
    o.groups = train::figures_groups_from_list(args.text_or("--only", "paper,moving,clusters,corridors"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--only: ") + e.what());
  }
  o.epochs = static_cast<int>(args.integer_or("--epochs", o.epochs, 1, 100000));
  o.seeds = static_cast<int>(args.integer_or("--seeds", o.seeds, 1, 1000));
  o.episodes_per_epoch = static_cast<int>(args.integer_or("--episodes-per-epoch", 0, 1, 1000000));
  o.eval_seeds = static_cast<int>(args.integer_or("--eval-seeds", o.eval_seeds, 1, 1000));
  o.eval_episodes = static_cast<int>(args.integer_or("--eval-episodes", o.eval_episodes, 1, 100000));
  o.jobs = static_cast<int>(args.integer_or("--jobs", o.jobs, 1, 64));
  if (args.has("--quick")) {
    // A smoke run: two curves in each of Figures 1 to 3 (the targets scenarios' runs stay).
    o.q_values = {25, 100};
    o.m_values = {2, 5};
  }
  args.finish();
  o.progress = [](const std::string& line) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  };
  // The whole scenario, before any run folder is made; every run varies only M and q, so the
  // base config's threads are every run's.
  const train::TrainConfig tc = train::parse_train_config(scenario::load_validated_config(o.config_path));
  policy::apply_training_settings(tc.torch_threads, tc.threads);
  const auto summary = train::run_figures(o);
  std::printf("figures written to %s in %.0f s (%s)\n", o.out_dir.c_str(), summary["seconds"].get<double>(),
              written_files(summary).c_str());
  return 0;
}

}  // namespace isac::cli
