// The "train" section of a scenario (no Torch): the TrainConfig struct and ONE table of its
// options (key, member, unit, allowed values, default, help) that drives parsing and
// validation, the JSON written to logs and checkpoints, and the options table of
// docs/learning.md (train_options_markdown; a test compares it with the docs). Modes are
// enums parsed once here; their config names live in one table each.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "agents/policy/policy_config.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::train {

// The optimiser: the paper's RMSProp, or Adam (MAPPO's).
enum class Optimizer { kRmsprop, kAdam };

// Who is credited with the world's reward (see train_options() "credit").
enum class Credit { kTeam, kAgent };

// The policy-gradient objective: the paper's A2C, PPO's clipped surrogate over several
// passes of each batch (Schulman et al. 2017), or MAPPO (Yu et al. 2022): PPO with a
// centralised critic on the global state, value normalisation, Huber value loss, minibatches
// and recurrent chunks (services/train/mappo.hpp).
enum class Algorithm { kA2c, kPpo, kMappo };

// What the value of a row is computed from: the actor network's own value head (the paper),
// or MAPPO's centralised critic, a separate network on the global state (global_state.hpp).
enum class CriticInput { kShared, kCentralised };

// The value loss: squared error, or Huber's (quadratic within huber_delta, linear beyond).
enum class ValueLoss { kMse, kHuber };

// The scripted teacher whose moves the policy is also trained to imitate (a cross-entropy
// term on the policy's own states, as in DAgger), or none (the paper).
enum class Imitation { kNone, kLawnmower, kGreedy, kReplanningLawnmower, kNearestCornerLawnmower };

// Config name of each optimiser, credit mode, algorithm and teacher ("rmsprop"; "team",
// "agent"; "a2c", "ppo"; "none", "lawnmower", "greedy": the scripted policy's name).
std::string optimizer_name(Optimizer optimizer);
std::string credit_name(Credit credit);
std::string algorithm_name(Algorithm algorithm);
std::string imitation_name(Imitation imitation);
std::string critic_input_name(CriticInput critic);
std::string value_loss_name(ValueLoss loss);

// The validated "train" section; every field is described in train_options().
struct TrainConfig {
  // The optimiser.
  Optimizer optimizer = Optimizer::kRmsprop;
  // RMSProp learning rate.
  double learning_rate = 1e-4;
  // beta, the weight of the value loss.
  double value_coef = 0.014;
  // Weight of the entropy bonus (0: the paper's loss).
  double entropy_coef = 0;
  // Gradient-norm clipping threshold (0: off).
  double grad_clip_norm = 0;
  // RMSProp smoothing constant.
  double rmsprop_alpha = 0.99;
  // RMSProp epsilon.
  double rmsprop_eps = 1e-5;
  // Episodes per update, all played side by side (one environment each).
  int batch_episodes = 5;
  // Episodes per epoch (a multiple of batch_episodes).
  int episodes_per_epoch = 50;
  // Epochs of a run.
  int epochs = 100;
  // Factor of the per-step reward before returns are formed.
  double reward_scale = 0.001;
  // Standardise the advantages of the policy term over the batch.
  bool normalize_advantage = false;
  // Who is credited with the reward.
  Credit credit = Credit::kTeam;
  // What the acting policy hears as other UAVs' messages during training.
  policy::CommMode comm = policy::CommMode::kChannel;
  // Curriculum: epochs that hear every message decoded before `comm` applies.
  int comm_perfect_epochs = 0;
  // GAE lambda (1: Monte-Carlo returns).
  double gae_lambda = 1.0;
  // Exploration bonus per newly visited grid cell (reward units; 0: off).
  double novelty_bonus = 0;
  // Side of a novelty grid cell (m).
  double novelty_cell_m = 100;
  // Communication bonus for a step with all of a UAV's messages decoded (reward units; 0: off).
  double comm_bonus = 0;
  // The comm bonus trains the power head alone.
  bool comm_bonus_power_only = false;
  // Weight of the power term with comm_bonus_power_only.
  double comm_bonus_power_weight = 1;
  // Every UAV earns the team's comm bonus even with agent credit.
  bool comm_bonus_team = false;
  // First epoch of the comm bonus.
  int comm_bonus_start_epoch = 0;
  // Threads of the update's large matrix products.
  int threads = 1;
  // Torch intra-op threads.
  int torch_threads = 1;
  // Threads of the rollout (capped at batch_episodes).
  int rollout_threads = 1;
  // The objective, and PPO's passes over each batch and clipping range of the ratio.
  Algorithm algorithm = Algorithm::kA2c;
  int ppo_epochs = 4;
  double ppo_clip = 0.2;
  // The teacher, the weight of its cross-entropy term and the epochs it applies in (the first N).
  Imitation imitation = Imitation::kNone;
  double imitation_coef = 1;
  int imitation_epochs = 1000000;
  // The first N epochs of imitation fly the teacher (behaviour cloning on its own trajectories,
  // no policy-gradient term); later imitation epochs fly the policy (DAgger: the teacher
  // labels the policy's states).
  int imitation_teacher_epochs = 0;
  // Weight of the policy-gradient term in the DAgger epochs (0: pure DAgger).
  double imitation_rl_weight = 1;
  // Learning rate of the imitation epochs (0: learning_rate).
  double imitation_learning_rate = 0;
  // While the teacher flies: the probability that a UAV's flown move is a uniformly random one
  // instead of the teacher's (the label stays the teacher's), so the clone sees how to recover.
  double imitation_noise = 0;
  // Whether the power head imitates the teacher's power too (the scripted teachers: the highest).
  bool imitation_power = false;
  // Lane spacing of the lawnmower teachers' sweep (m); 0: baselines.lawnmower_lane_spacing_m.
  double imitation_lane_spacing_m = 0;
  // The discount of the returns the learner forms (0: reward.discount, the paper's).
  double gamma = 0;
  // The discount in force: gamma, or the scenario's reward.discount when gamma is 0.
  double discount(double reward_discount) const { return gamma > 0 ? gamma : reward_discount; }
  // Adam's epsilon (optimizer adam).
  double adam_eps = 1e-5;
  // MAPPO (algorithm mappo only): the critic's input, its coverage grid (cells per side),
  // hidden width and learning rate (0: learning_rate).
  CriticInput critic = CriticInput::kCentralised;
  int critic_grid = 8;
  int critic_hidden = 64;
  double critic_learning_rate = 0;
  // MAPPO: value normalisation (running mean and std of the returns, debiased EMA with
  // weight value_norm_beta per update).
  bool value_norm = false;
  double value_norm_beta = 0.99999;
  // MAPPO: the value loss, Huber's delta, and the clip of the value's change against the
  // rollout's (0: off).
  ValueLoss value_loss = ValueLoss::kMse;
  double huber_delta = 10;
  double value_clip = 0;
  // MAPPO: orthogonal initial weights (gain sqrt 2 hidden, 0.01 policy heads, 1 value).
  bool orthogonal_init = false;
  // MAPPO: the update recomputes the actor over chunks of this many steps, each started from
  // the LSTM states the rollout had (0: whole episodes from zero states).
  int data_chunk_length = 0;
  // MAPPO: minibatches per pass (of the batch's chunks, in a seeded random order).
  int minibatches = 1;
};

// One option of the train section: everything the parser, the JSON writer and the docs know.
struct TrainOption {
  // Key in the train section ("learning_rate").
  std::string key;
  // Unit of the value ("" when it has none).
  std::string unit;
  // Allowed values as the docs and errors write them ("[1e-8, 1]", "`team`, `agent`").
  std::string allowed;
  // What it does (one line of docs/learning.md).
  std::string help;
  // Reads and validates the key from `reader` into the config when present (sim::ConfigError
  // "train.key = value: expected ...").
  std::function<void(sim::JsonReader& reader, TrainConfig& config)> read;
  // The value as JSON (numbers, booleans, mode names).
  std::function<nlohmann::json(const TrainConfig& config)> json;
};

// Every option of the train section, in the order of the docs table.
const std::vector<TrainOption>& train_options();

// The values that `algorithm: "mappo"` gives the keys a train section leaves out: the
// defaults of Yu et al. 2022 and marlbenchmark/on-policy (key, value).
const std::vector<std::pair<std::string, nlohmann::json>>& mappo_defaults();
// Whether only algorithm mappo reads the option `key` (another algorithm's section that sets
// it is rejected, and its JSON leaves it out).
bool is_mappo_only_option(const std::string& key);

// Reads and validates config.train alone; unknown keys are rejected (sim::ConfigError naming
// the key, its value and what was expected). Every program's config load runs this.
TrainConfig parse_train_section(const sim::Config& config);
// parse_train_section, and the scenario can be trained (uav.count >= 2).
TrainConfig parse_train_config(const sim::Config& config);
// The same, errors prefixed with "<file>: " (the file `config` was read from).
TrainConfig parse_train_config(const sim::Config& config, const std::string& file);
// The train config as JSON (for logs and checkpoints).
nlohmann::json train_config_json(const TrainConfig& config);
// The options table of docs/learning.md (header, separator and one row per option).
std::string train_options_markdown();

}  // namespace isac::train
