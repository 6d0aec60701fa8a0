// The throughput benchmark of the whole training loop (`isac bench`), on the trainer's public
// interface (no Torch here).
#include <algorithm>
#include <chrono>

#include "agents/policy/policy.hpp"
#include "services/sim/world.hpp"
#include "services/train/trainer.hpp"

namespace isac::train {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

TrainBench bench_training(sim::Config config, int envs, int updates, uint64_t seed) {
  config.train["batch_episodes"] = envs;
  config.train["episodes_per_epoch"] = envs;
  Trainer trainer(config, seed);
  trainer.run_update();  // warm-up
  TrainBench b;
  b.envs = envs;
  b.updates = updates;
  b.threads = trainer.train_config().threads;
  b.rollout_threads = std::clamp(trainer.train_config().rollout_threads, 1, envs);
  b.parameters = trainer.policy().num_parameters();
  const auto t0 = Clock::now();
  for (int u = 0; u < updates; ++u) {
    const EpochStats s = trainer.run_update();
    b.env_steps += s.env_steps;
    b.rollout_seconds += s.rollout_seconds;
    b.update_seconds += s.update_seconds;
  }
  b.seconds = seconds_since(t0);
  b.env_steps_per_s = b.seconds > 0 ? b.env_steps / b.seconds : 0;
  // One UAV's decision at batch 1.
  const sim::Model model = sim::make_model(config);
  policy::UavActor uav(trainer.policy(), model.num_uavs, policy::PowerMode::kLearned, model.num_message_slots);
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, 0));
  uav.reset(seed, 0, 0);
  const int reps = 2000;
  for (int i = 0; i < 100; ++i) uav.act(state.obs.data(), state.adapted.data());
  const auto t1 = Clock::now();
  for (int i = 0; i < reps; ++i) uav.act(state.obs.data(), state.adapted.data());
  b.uav_decision_us = 1e6 * seconds_since(t1) / reps;
  return b;
}

}  // namespace isac::train
