// isac figures: reproduces the paper's three figures, adds the moving-target scenario's
// coverage figures (--moving-config, default config/moving.json) and the comparison table
// (the runs in services/train/figures.hpp, the figures and the table from services/report).
// Built only with LibTorch.
#include <cstdio>
#include <iostream>

#include "agents/policy/process_settings.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/train/figures.hpp"
#include "services/train/trainer.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

int run_figures(int argc, char** argv, int first) {
  Args args(argc, argv, first,
            {"--out", "--config", "--moving-config", "--epochs", "--seeds", "--episodes-per-epoch", "--eval-seeds",
             "--eval-episodes", "--jobs"},
            {"--quick"});
  train::FiguresOptions o;
  o.out_dir = args.text("--out");
  o.config_path = args.text_or("--config", default_config_path());
  o.moving_config_path = args.text_or("--moving-config", config_dir() + "/moving.json");
  o.epochs = static_cast<int>(args.integer_or("--epochs", o.epochs, 1, 100000));
  o.seeds = static_cast<int>(args.integer_or("--seeds", o.seeds, 1, 1000));
  o.episodes_per_epoch = static_cast<int>(args.integer_or("--episodes-per-epoch", 0, 1, 1000000));
  o.eval_seeds = static_cast<int>(args.integer_or("--eval-seeds", o.eval_seeds, 1, 1000));
  o.eval_episodes = static_cast<int>(args.integer_or("--eval-episodes", o.eval_episodes, 1, 100000));
  o.jobs = static_cast<int>(args.integer_or("--jobs", o.jobs, 1, 64));
  if (args.has("--quick")) {
    // A smoke run: two curves in each of Figures 1 to 3 (the moving-target runs stay).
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
  std::printf(
      "figures written to %s in %.0f s (summary.json, fig1_coverage, fig2_reward, fig3_efficiency, "
      "fig4_moving_coverage, fig5_moving_instant_coverage, comparison.md, comparison_moving.md)\n",
      o.out_dir.c_str(), summary["seconds"].get<double>());
  return 0;
}

}  // namespace isac::cli
