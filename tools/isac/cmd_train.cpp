// isac train: A2C training with a progress line per epoch, logs and checkpoints in --out, in
// one process or as one rank of a data-parallel run (--world-size, --rank, --master);
// isac bench train: env-steps/s of the whole training loop. Built only with LibTorch.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <thread>

#include "agents/policy/policy.hpp"
#include "agents/policy/process_settings.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/train/distributed.hpp"
#include "services/train/trainer.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

namespace {

std::string format_eta(double seconds) {
  char buf[32];
  const long s = static_cast<long>(seconds + 0.5);
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

}  // namespace

int run_train(int argc, char** argv, int first) {
  Args args(argc, argv, first,
            {"--config", "--out", "--seed", "--epochs", "--resume", "--world-size", "--rank", "--master",
             "--dist-timeout-s"});
  const std::string resume_dir = args.text_or("--resume", "");
  std::string out_dir = args.text_or("--out", resume_dir);
  const std::string config_path = args.text_or("--config", default_config_path());
  const long seed = args.integer_or("--seed", 1, 0, 9223372036854775807L);
  const long epochs = args.integer_or("--epochs", 0, 1, 1000000);
  const auto optional = [&](const char* flag) -> std::optional<std::string> {
    const std::string absent(1, '\0');  // no command-line argument holds a NUL
    const std::string value = args.text_or(flag, absent);
    return value == absent ? std::nullopt : std::optional<std::string>(value);
  };
  const auto world_size = optional("--world-size"), rank = optional("--rank"), master = optional("--master"),
             timeout_s = optional("--dist-timeout-s");
  args.finish();
  train::DistOptions dist;
  try {
    dist = train::resolve_dist_options(world_size, rank, master, timeout_s,
                                       [](const char* name) { return std::getenv(name); });
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (out_dir.empty()) throw UsageError("--out is required");
  if (!resume_dir.empty() &&
      std::filesystem::weakly_canonical(out_dir) != std::filesystem::weakly_canonical(resume_dir)) {
    throw UsageError("--resume continues the run in its own folder; give no --out or the same one");
  }
  train::RunOptions o;
  o.config_path = config_path;
  o.out_dir = out_dir;
  o.seed = static_cast<uint64_t>(seed);
  o.epochs = static_cast<int>(epochs);
  o.resume = !resume_dir.empty();
  // The ranks of a data-parallel run meet first, so that rank 0's failures reach the others.
  std::unique_ptr<train::Collective> collective;
  if (dist.world_size > 1) collective = train::connect_collective(dist);
  o.collective = collective.get();
  const auto apply_settings = [](const sim::Config& run_config) {
    const train::TrainConfig tc = train::parse_train_config(run_config);
    policy::apply_training_settings(tc.torch_threads, tc.threads);
  };
  if (dist.rank != 0) {
    // The run (config, state, epochs) comes from rank 0; this rank writes nothing.
    o.on_config = apply_settings;
    const int run = train::run_training(o);
    std::printf("rank %d of %d: trained %d epoch(s)\n", dist.rank, dist.world_size, run);
    return 0;
  }
  try {
    // The process-wide settings of the run's config (a resumed run's is in its checkpoint); a
    // fresh run's whole config is validated first.
    const sim::Config run_config =
        o.resume ? sim::parse_config(policy::Policy::load(train::checkpoint_path(out_dir)).trained_config())
                 : scenario::load_validated_config(config_path);
    apply_settings(run_config);
  } catch (const std::exception& e) {
    if (collective) train::refuse_run(*collective, e.what());
    throw;
  }
  o.on_epoch = [](const train::EpochStats& s, int target, double eta_s) {
    std::printf(
        "epoch %4d/%d  coverage %5.1f %%  instant %5.1f %%  reward %9.2f  efficiency %5.1f %%  "
        "loss %9.4g  entropy %5.3f  %7.0f env-steps/s  ETA %s\n",
        s.epoch, target, 100 * s.coverage, 100 * s.instant_coverage, s.discounted_reward, 100 * s.efficiency,
        s.total_loss, s.entropy, s.env_steps_per_s, format_eta(eta_s).c_str());
    std::fflush(stdout);
  };
  const int run = train::run_training(o);
  std::printf("trained %d epoch(s); checkpoint %s\n", run, train::checkpoint_path(out_dir).c_str());
  return 0;
}

int run_bench_train(int argc, char** argv, int first) {
  Args args(argc, argv, first, {"--config", "--envs", "--updates", "--threads", "--rollout-threads", "--seed"},
            {"--json"});
  const std::string config_path = args.text_or("--config", default_config_path());
  const int envs = static_cast<int>(args.integer_or("--envs", 5, 1, 4096));
  const int updates = static_cast<int>(args.integer_or("--updates", envs >= 32 ? 3 : 20, 1, 100000));
  const long seed = args.integer_or("--seed", 1, 0, 9223372036854775807L);
  // A throughput benchmark uses the machine: every core for the products and the rollout,
  // unless told otherwise (a training run takes both from its config, 1 by default).
  const long cores = std::max(1u, std::thread::hardware_concurrency());
  const long threads = args.integer_or("--threads", cores, 1, 256);
  const long rollout_threads = args.integer_or("--rollout-threads", cores, 1, 256);
  const bool json = args.has("--json");
  args.finish();
  sim::Config config = scenario::load_validated_config(config_path);
  config.train["threads"] = threads;
  config.train["rollout_threads"] = rollout_threads;
  const train::TrainConfig tc = train::parse_train_config(config, config_path);  // errors name the file
  policy::apply_training_settings(tc.torch_threads, tc.threads);
  const train::TrainBench b = train::bench_training(config, envs, updates, static_cast<uint64_t>(seed));
  const nlohmann::json out = {{"benchmark", "train"},
                              {"envs", b.envs},
                              {"uavs", config.uav.count},
                              {"targets", config.targets.count},
                              {"steps_per_episode", config.episode.max_steps},
                              {"updates", b.updates},
                              {"env_steps", b.env_steps},
                              {"seconds", b.seconds},
                              {"env_steps_per_s", b.env_steps_per_s},
                              {"rollout_seconds", b.rollout_seconds},
                              {"update_seconds", b.update_seconds},
                              {"uav_decision_us", b.uav_decision_us},
                              {"parameters", b.parameters},
                              {"threads", b.threads},
                              {"rollout_threads", b.rollout_threads}};
  if (json) {
    std::cout << out.dump() << "\n";
  } else {
    std::printf(
        "train: M=%d q=%d, %d envs per update, %d updates, %d + %d threads: %.0f env-steps/s "
        "(rollout %.2f s, update %.2f s); one UAV decision %.1f us\n",
        config.uav.count, config.targets.count, b.envs, b.updates, b.threads, b.rollout_threads, b.env_steps_per_s,
        b.rollout_seconds, b.update_seconds, b.uav_decision_us);
  }
  return 0;
}

}  // namespace isac::cli
