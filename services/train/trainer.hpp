// Trainer: centralised A2C training of the shared-parameter policy (no Torch in this
// header). One update plays batch_episodes whole episodes side by side with a
// no-autograd forward per step, then recomputes the rollout with autograd in one batched
// forward and backward and takes one RMSProp step on the paper's loss
//   (1/T') sum_m sum_t [ -(log pi_mov + log pi_pow)(G_t - V) + beta (G_t - V)^2 ] - entropy bonus,
// G_t the discounted return of the scaled team reward. An epoch is episodes_per_epoch
// episodes. Episode e of a run seeded with `seed` is played with the world seed
// episode_world_seed(seed, e) and the agent seeds agent_seed(seed, e, m).
// Data-parallel (a Collective of N ranks): rank r plays its contiguous share of each batch's
// episodes (the same episode indices, hence seeds, as one process playing the whole batch),
// the gradients are summed weighted by each rank's share, every rank takes the same step, and
// each update's stats are the whole batch's.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "agents/policy/policy.hpp"
#include "services/sim/config.hpp"
#include "services/sim/world.hpp"
#include "services/train/distributed.hpp"
#include "services/train/epoch_stats.hpp"
#include "services/train/train_config.hpp"

namespace isac::train {

// A training run in memory.
class Trainer {
 public:
  // A fresh run of `config` seeded with `seed`; one rank of a data-parallel run when
  // `collective` has more than one rank (it must outlive the trainer).
  Trainer(const sim::Config& config, uint64_t seed, Collective* collective = nullptr);
  // Continues the run saved in `checkpoint_path` (on the ranks of `collective`, if given).
  static std::unique_ptr<Trainer> resume(const std::string& checkpoint_path, Collective* collective = nullptr);
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  // Plays and learns one epoch.
  EpochStats run_epoch();
  // One update (batch_episodes episodes + one gradient step); the stats of that batch.
  EpochStats run_update();
  // Writes the checkpoint atomically (config, network, optimiser, RNG state, counters).
  void save_checkpoint(const std::string& path) const;

  // Epochs finished, episodes played, and the epoch count the run aims for.
  int epoch() const;
  uint64_t episodes_done() const;
  int target_epochs() const;
  // Changes the epoch count the run aims for.
  void set_target_epochs(int epochs);
  uint64_t seed() const;
  const TrainConfig& train_config() const;
  const sim::Config& config() const;
  // The policy being trained (shares the weights).
  const policy::Policy& policy() const;
  // All parameters flattened (for tests).
  std::vector<float> flat_parameters() const;
  // Replaces the reward of the rollouts (for tests): called after every step with the step
  // index, the state, the actions taken and the per-UAV reward row [env][uav] to overwrite
  // (it holds the configured, unscaled reward as credited).
  using RewardOverride =
      std::function<void(int step, const sim::BatchState&, const sim::BatchActions&, std::vector<float>& rewards)>;
  void set_reward_override(RewardOverride f);

 private:
  struct Impl;
  explicit Trainer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Throughput of the whole training loop.
struct TrainBench {
  int envs = 0, updates = 0;
  long env_steps = 0;
  double seconds = 0, env_steps_per_s = 0, rollout_seconds = 0, update_seconds = 0;
  // One UAV's decision (batch 1, no autograd), mean microseconds.
  double uav_decision_us = 0;
  int64_t parameters = 0;
  int threads = 1, rollout_threads = 1;
};

// Times `updates` updates (after one warm-up) with batch_episodes = envs.
TrainBench bench_training(sim::Config config, int envs, int updates, uint64_t seed);

// Options of a logged, checkpointed run (`isac train`).
struct RunOptions {
  // Scenario file (ignored when resuming: the checkpoint holds the config).
  std::string config_path;
  // Output folder: checkpoint.pt, log.csv, log.jsonl, config.json.
  std::string out_dir;
  uint64_t seed = 1;
  // Overrides train.epochs when > 0.
  int epochs = 0;
  // Continue the run in out_dir from its checkpoint.
  bool resume = false;
  // Called after each epoch's checkpoint with the stats and the estimated seconds left (rank 0 only).
  std::function<void(const EpochStats&, int target_epochs, double eta_s)> on_epoch;
  // The ranks of a data-parallel run (nullptr: this process alone). Rank 0 owns out_dir (lock,
  // logs, checkpoints) and sends the run's start (its checkpoint) to the others, which write
  // nothing to out_dir and ignore config_path, seed, epochs and resume.
  Collective* collective = nullptr;
  // Called on the ranks other than 0 with the run's config once rank 0 has sent it, before
  // their trainer is built (for the process-wide settings).
  std::function<void(const sim::Config&)> on_config;
};

// Runs (or resumes) training, logging and checkpointing every epoch; returns epochs run now.
int run_training(const RunOptions& options);

// On rank 0 of a data-parallel run that fails before run_training: tells the other ranks,
// which are waiting for its start, why (they throw std::runtime_error naming it).
void refuse_run(Collective& collective, const std::string& why);

// Path of the checkpoint inside a run folder.
std::string checkpoint_path(const std::string& out_dir);

}  // namespace isac::train
