// Trainer: centralised A2C training of the shared-parameter policy (no Torch in this
// header). One update plays batch_episodes whole episodes side by side with a
// no-autograd forward per step, then recomputes the rollout with autograd in one batched
// forward and backward and takes one RMSProp step on the paper's loss
//   (1/T') sum_m sum_t [ -(log pi_mov + log pi_pow)(G_t - V) + beta (G_t - V)^2 ] - entropy bonus,
// G_t the discounted return of the scaled team reward. An epoch is episodes_per_epoch
// episodes. Episode e of a run seeded with `seed` is played with the world seed
// episode_world_seed(seed, e) and the agent seeds agent_seed(seed, e, m).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "agents/policy/policy.hpp"
#include "services/sim/config.hpp"
#include "services/sim/world.hpp"

namespace isac::train {

// The validated "train" section.
struct TrainConfig {
  // Only "rmsprop" (the paper's optimiser).
  std::string optimizer = "rmsprop";
  double learning_rate = 1e-4;
  // beta, the weight of the value loss.
  double value_coef = 0.014;
  // Weight of the entropy bonus (0: the paper's loss).
  double entropy_coef = 0;
  // Gradient-norm clipping threshold (0: off).
  double grad_clip_norm = 0;
  // RMSProp smoothing constant and epsilon.
  double rmsprop_alpha = 0.99, rmsprop_eps = 1e-5;
  // Episodes per update, all played side by side (one environment each).
  int batch_episodes = 5;
  // Episodes per epoch (a multiple of batch_episodes).
  int episodes_per_epoch = 50;
  // Epochs of a run.
  int epochs = 100;
  // The per-step team reward is multiplied by this before forming returns.
  double reward_scale = 0.001;
  // Standardise the advantages of the policy term over the batch (zero mean, unit std).
  bool normalize_advantage = false;
  // Who is credited with the reward: "team" (the paper: every UAV gets the team reward) or
  // "agent" (each UAV gets its own share of it: the reward of its own sensed links, or, with
  // reward.mode new_targets, the new targets it sensed, split among the UAVs that sensed the
  // same new target in the same step; the shares sum to the team reward).
  std::string credit = "team";
  // What the acting policy receives as other UAVs' messages during training: "channel" (the
  // world model's decoded / detected / lost messages, the paper), "perfect" (every message
  // decoded) or "none" (zeroed); evaluation chooses separately (isac eval --comm).
  std::string comm = "channel";
  // Curriculum: the first this many epochs hear every message decoded ("perfect"), the rest
  // `comm` (0 = off). A policy trained on perfect messages learns to read them; one trained
  // on the lossy channel from the start learned to ignore them (docs/learning.md).
  int comm_perfect_epochs = 0;
  // Generalised advantage estimation: 1 = Monte-Carlo returns (the default); < 1 uses
  // A_t = sum_k (gamma lambda)^k delta_{t+k}, delta_t = r_t + gamma V_{t+1} - V_t, and the
  // value target A_t + V_t.
  double gae_lambda = 1.0;
  // Exploration shaping (0: off, the paper): a UAV that enters a cell of the
  // novelty_cell_m x novelty_cell_m grid over the area that no UAV of its environment has
  // visited this episode earns novelty_bonus (in reward units, before reward_scale), on top
  // of the configured reward; with credit "team" the bonuses of all UAVs are summed into
  // the team reward. The logged rewards stay the world's.
  double novelty_bonus = 0;
  double novelty_cell_m = 100;
  // Communication shaping (0: off, the paper): a UAV earns comm_bonus times the share of
  // its M - 1 messages of the step that were decoded (with credit "team", summed over UAVs).
  double comm_bonus = 0;
  // When true the communication bonus trains the power head alone: it is kept out of the
  // reward of the move head and the critic, and the power term of the policy loss is
  // weighted by the (batch-centred; standardised with normalize_advantage) discounted
  // return of the bonus instead. The moves then cannot earn it by flocking together.
  bool comm_bonus_power_only = false;
  // Weight of that power term against the move term (1: equal, both standardised); a smaller
  // one keeps the power head's gradient from drowning the move head's in the shared layers.
  double comm_bonus_power_weight = 1;
  // Every UAV earns the team's comm bonus (the sum over UAVs) even with agent credit: a UAV
  // then also pays for the interference its power causes to the others' messages.
  bool comm_bonus_team = false;
  // The comm bonus applies from this epoch on (0: from the start).
  int comm_bonus_start_epoch = 0;
  // Threads of the update's large matrix products (policy/gemm.hpp).
  int threads = 1;
  // Torch intra-op threads (its element-wise operators; a second one did not help here).
  int torch_threads = 1;
  // Threads of the rollout: the batch's environments are split into this many contiguous
  // parts, each acted and stepped by its own thread for the whole episode (the parts never
  // meet: each environment has its own generators and LSTM rows). The result does not depend
  // on it (tested); capped at batch_episodes.
  int rollout_threads = 1;
};

// Reads and validates config.train; unknown keys are rejected (sim::ConfigError).
TrainConfig parse_train_config(const sim::Config& config);
// The train config as JSON (for logs and checkpoints).
nlohmann::json train_config_json(const TrainConfig& config);

// What one epoch did, averaged over its episodes and updates.
struct EpochStats {
  // 1-based index of the finished epoch.
  int epoch = 0;
  int episodes = 0, updates = 0;
  // Means over the epoch's training episodes (fractions in [0, 1]; reward unscaled).
  double coverage = 0, instant_coverage = 0, discounted_reward = 0, efficiency = 0;
  // Mean loss terms over the updates: policy term, value term (before beta), entropy per
  // agent and step (moves + powers, nats), total loss, gradient norm before clipping.
  double policy_loss = 0, value_loss = 0, entropy = 0, total_loss = 0, grad_norm = 0;
  // Environment steps (one step of one environment with all its UAVs) and wall time.
  long env_steps = 0;
  double seconds = 0, rollout_seconds = 0, update_seconds = 0, env_steps_per_s = 0;
};

// The stats as a JSON object (the JSONL log line), and the CSV header and row.
nlohmann::json epoch_stats_json(const EpochStats& s);
std::string epoch_stats_csv_header();
std::string epoch_stats_csv_row(const EpochStats& s);

// A training run in memory.
class Trainer {
 public:
  // A fresh run of `config` seeded with `seed`.
  Trainer(const sim::Config& config, uint64_t seed);
  // Continues the run saved in `checkpoint_path`.
  static std::unique_ptr<Trainer> resume(const std::string& checkpoint_path);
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
  // Called after each epoch's checkpoint with the stats and the estimated seconds left.
  std::function<void(const EpochStats&, int target_epochs, double eta_s)> on_epoch;
};

// Runs (or resumes) training, logging and checkpointing every epoch; returns epochs run now.
int run_training(const RunOptions& options);

// Path of the checkpoint inside a run folder.
std::string checkpoint_path(const std::string& out_dir);

}  // namespace isac::train
