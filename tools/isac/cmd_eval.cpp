// isac eval: plays N episodes of a swarm and reports coverage, reward and message
// efficiency per episode (a progress line each) and as a summary (--json: one object).
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"
#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "tools/isac/commands.hpp"
#ifdef ISAC_HAVE_TORCH
#include "agents/policy/policy.hpp"
#include "agents/policy/process_settings.hpp"
#endif

namespace isac::cli {

int run_eval(int argc, char** argv, int first) {
  Args args(argc, argv, first, {"--config", "--policy", "--episodes", "--seed", "--comm", "--power", "--actions"},
            {"--json"});
  const std::string config_path = args.text_or("--config", default_config_path());
  const std::string policy = args.text("--policy");
  const long episodes = args.integer_or("--episodes", 5, 1, 1000000);
  const long seed = args.integer_or("--seed", 1, 0, 9223372036854775807L);
  const std::string comm = args.text_or("--comm", "channel");
  const std::string power = args.text_or("--power", "learned");
  const std::string actions = args.text_or("--actions", "sampled");
  const bool json = args.has("--json");
  args.finish();
  if (comm != "channel" && comm != "none" && comm != "perfect") {
    throw UsageError("--comm \"" + comm + "\": expected channel, none or perfect");
  }
  if (power != "learned" && power != "max") throw UsageError("--power \"" + power + "\": expected learned or max");
  if (actions != "sampled" && actions != "argmax") {
    throw UsageError("--actions \"" + actions + "\": expected sampled or argmax");
  }
  const bool known = scripted::is_scripted_policy(policy);
  const auto progress = [&](int e, const sim::EpisodeResult& r) {
    if (json) return;
    std::printf(
        "episode %3d  coverage %5.1f %%  instant %5.1f %%  discounted reward %9.2f  "
        "reward(dB sum) %9.1f  efficiency %5.1f %%\n",
        e, 100 * r.coverage, 100 * r.instant_coverage_mean, r.discounted_reward, r.total_reward_db_sum,
        100 * r.efficiency);
    std::fflush(stdout);
  };
  const sim::Model model = sim::make_model(scenario::load_validated_config(config_path));
  std::vector<sim::EpisodeResult> results;
  std::string name = policy;
  if (known) {
    if (comm != "channel" || power != "learned" || actions != "sampled") {
      throw UsageError("--comm, --power and --actions apply to a learned policy (--policy CHECKPOINT) only");
    }
    results = scripted::run_scripted_episodes(model, policy, static_cast<int>(episodes), static_cast<uint64_t>(seed),
                                              16, progress);
  } else {
#ifdef ISAC_HAVE_TORCH
    if (!std::filesystem::is_regular_file(policy)) {
      throw UsageError("--policy \"" + policy + "\": expected " + scripted::scripted_policy_list("a checkpoint file"));
    }
    policy::keep_freed_memory();
    const policy::Policy learned = policy::Policy::load(policy);
    results = policy::run_policy_episodes(
        model, learned, policy::parse_comm_mode(comm), policy::parse_power_mode(power), static_cast<int>(episodes),
        static_cast<uint64_t>(seed), 16, progress, policy::parse_action_mode(actions));
    name = "marl";
#else
    throw UsageError("--policy \"" + policy + "\": expected " + scripted::scripted_policy_list() +
                     " (checkpoints need a build with LibTorch)");
#endif
  }
  auto summary = sim::summarize_episodes(name, results);
  if (!known) {
    summary["checkpoint"] = policy;
    summary["comm"] = comm;
    summary["power"] = power;
    summary["actions"] = actions;
  }
  if (json) {
    std::cout << summary.dump() << "\n";
  } else {
    std::printf(
        "%s over %ld episodes: coverage %.1f ± %.1f %%, instant coverage %.1f ± %.1f %%, discounted reward "
        "%.2f ± %.2f, efficiency %.1f ± %.1f %%\n",
        name.c_str(), episodes, 100 * summary["coverage_mean"].get<double>(),
        100 * summary["coverage_std"].get<double>(), 100 * summary["instant_coverage_mean"].get<double>(),
        100 * summary["instant_coverage_std"].get<double>(), summary["discounted_reward_mean"].get<double>(),
        summary["discounted_reward_std"].get<double>(), 100 * summary["efficiency_mean"].get<double>(),
        100 * summary["efficiency_std"].get<double>());
  }
  return 0;
}

}  // namespace isac::cli
