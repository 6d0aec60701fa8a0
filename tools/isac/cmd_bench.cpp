// isac bench sim: env-steps per second of the world model on one thread, and the time per
// part of the step (sensing, radio, messages, observations) from a second, timed run.
#include <cstdio>
#include <iostream>

#include "services/cli/args.hpp"
#include "services/cli/config_path.hpp"
#include "services/scenario/validated_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/throughput.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

int run_bench(int argc, char** argv, int first) {
#ifdef ISAC_HAVE_TORCH
  if (first < argc && std::string(argv[first]) == "train") return run_bench_train(argc, argv, first + 1);
#else
  if (first < argc && std::string(argv[first]) == "train") {
    throw UsageError("bench train needs a build with LibTorch (ISAC_WITH_TORCH=ON)");
  }
#endif
  if (first < argc && (std::string(argv[first]) == "--help" || std::string(argv[first]) == "-h")) throw HelpRequested();
  if (first >= argc || std::string(argv[first]) != "sim") {
    throw UsageError("expected a benchmark name: sim or train");
  }
  Args args(argc, argv, first + 1, {"--config", "--envs", "--uavs", "--targets", "--steps"}, {"--json"});
  const std::string config_path = args.text_or("--config", default_config_path());
  sim::Config config = scenario::load_validated_config(config_path);
  const int envs = static_cast<int>(args.integer_or("--envs", 1, 1, 100000));
  config.uav.count = static_cast<int>(args.integer_or("--uavs", config.uav.count, 1, 1000));
  config.targets.count = static_cast<int>(args.integer_or("--targets", config.targets.count, 1, 1000000));
  const int steps = static_cast<int>(args.integer_or("--steps", 20000 / envs + 100, 1, 100000000));
  const bool json = args.has("--json");
  args.finish();
  const sim::Model model = sim::make_model(config);
  const auto r = sim::measure_step_throughput(model, envs, steps, 1);
  // A second, timed run of the same steps for the parts (its clock reads are not in `r`).
  sim::StepProfile profile;
  const auto timed = sim::measure_step_throughput(model, envs, steps, 1, &profile);
  const double per_step_us = timed.env_steps > 0 ? 1e6 / static_cast<double>(timed.env_steps) : 0;
  const nlohmann::json parts = {{"move", profile.move_s * per_step_us},
                                {"sensing", profile.sensing_s * per_step_us},
                                {"radio", profile.radio_s * per_step_us},
                                {"messages", profile.messages_s * per_step_us},
                                {"observations", profile.observations_s * per_step_us},
                                {"actions", timed.actions_s * per_step_us},
                                {"resets", timed.resets_s * per_step_us}};
  nlohmann::json out = {{"benchmark", "sim"},
                        {"envs", envs},
                        {"uavs", model.num_uavs},
                        {"base_stations", model.num_bs},
                        {"targets", model.num_targets},
                        {"steps", steps},
                        {"env_steps", r.env_steps},
                        {"seconds", r.seconds},
                        {"env_steps_per_s", r.env_steps_per_s},
                        {"cpu_seconds", r.cpu_seconds},
                        {"env_steps_per_cpu_s", r.cpu_seconds > 0 ? r.env_steps / r.cpu_seconds : 0},
                        {"us_per_env_step", r.env_steps ? 1e6 * r.seconds / r.env_steps : 0},
                        {"threads", 1}};
  // Microseconds per env-step in each part of the step, and in the bench's own actions and resets.
  out["parts_us_per_env_step"] = parts;
  if (json) {
    std::cout << out.dump() << "\n";
  } else {
    std::printf("sim: M=%d K=%d q=%d, %d envs x %d steps on 1 thread: %.0f env-steps/s (%.2f us each)\n",
                model.num_uavs, model.num_bs, model.num_targets, envs, steps, r.env_steps_per_s,
                out["us_per_env_step"].get<double>());
    std::printf(
        "  us per env-step: move %.2f, sensing %.2f, radio %.2f, messages %.2f, observations %.2f"
        " (bench: actions %.2f, resets %.2f)\n",
        parts["move"].get<double>(), parts["sensing"].get<double>(), parts["radio"].get<double>(),
        parts["messages"].get<double>(), parts["observations"].get<double>(), parts["actions"].get<double>(),
        parts["resets"].get<double>());
  }
  return 0;
}

}  // namespace isac::cli
