// Rollout of the trainer (no Torch): the curriculum of an epoch (which epochs imitate, fly the
// teacher, hear perfectly, earn the comm bonus) and the playing of one batch of episodes, this
// rank's environments side by side with the no-autograd BatchActor (in rollout parts on their
// own threads), recording per (step, environment, UAV) row what the update recomputes: the
// network inputs, the adapted messages heard, the moves and powers taken and the scaled
// rewards (the comm bonus apart with comm_bonus_power_only). trainer.cpp (Torch) holds the
// network, the update and the checkpoints.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "agents/policy/policy.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"
#include "services/train/reward_shaping.hpp"
#include "services/train/teacher.hpp"
#include "services/train/train_config.hpp"

namespace isac::train {

// What the curriculum of `tc` does in epoch `epoch` (from the epoch counter alone, so a
// resumed run gets the same).
struct Curriculum {
  const TrainConfig& tc;
  int epoch;

  // Whether the teacher's term applies.
  bool imitating() const { return tc.imitation != Imitation::kNone && epoch < tc.imitation_epochs; }
  // Whether the teacher's moves are flown (behaviour cloning).
  bool teacher_flies() const { return imitating() && epoch < tc.imitation_teacher_epochs; }
  // The weight of the policy-gradient term: 0 while the teacher flies (the taken moves are
  // not the policy's), imitation_rl_weight in the DAgger epochs, else 1.
  double policy_term_weight() const {
    if (teacher_flies()) return 0;
    return imitating() ? tc.imitation_rl_weight : 1;
  }
  // The communication bonus in force (0 before train.comm_bonus_start_epoch).
  double comm_bonus() const { return epoch >= tc.comm_bonus_start_epoch ? tc.comm_bonus : 0.0; }
  // Whether the comm bonus trains the power head apart (the rollout's comm buffer).
  bool split_comm() const { return comm_bonus() > 0 && tc.comm_bonus_power_only; }
  // The learning rate (train.imitation_learning_rate while imitating).
  double learning_rate() const {
    return imitating() && tc.imitation_learning_rate > 0 ? tc.imitation_learning_rate : tc.learning_rate;
  }
  // What the network hears (perfect channels for the first comm_perfect_epochs).
  policy::CommMode hears() const { return epoch < tc.comm_perfect_epochs ? policy::CommMode::kPerfect : tc.comm; }
};

// What one batch's rollout recorded, per (step, environment, UAV) row (step-major: row
// t * rows + env * M + uav); the update reads them (and turns comm in place into its returns).
struct RolloutBuffers {
  // Network inputs [row][input_size] and adapted messages heard [row][M - 1][adapted_size].
  std::vector<float> obs, adapted;
  // Moves and power levels taken [row].
  std::vector<int64_t> move, power;
  // The scaled reward credited [row].
  std::vector<float> reward;
  // The communication bonus [row] (comm_bonus_power_only; unscaled).
  std::vector<float> comm;
  // MAPPO only (empty otherwise): the log-probabilities of the move and power taken under the
  // acting policy [row]; the centralised critic's input [row][global_state_size]; and the
  // actor's LSTM states at the start of each chunk of train.data_chunk_length steps (chunk
  // k starts at step k L): observation LSTM [k][env * M + uav][s], message LSTM
  // [k][(env * M + uav) * slots + slot][s].
  std::vector<float> logp_move, logp_power, global_state;
  std::vector<float> chunk_obs_h, chunk_obs_c, chunk_msg_h, chunk_msg_c;
};

// The chunks of a rollout of `steps` steps for the update: their length (train.data_chunk_length,
// or the whole episode when that is 0 or longer) and count (the last may be shorter).
struct ChunkLayout {
  int length = 0, count = 0;
  // Steps of chunk k.
  int steps_of(int k, int steps) const { return k + 1 < count ? length : steps - length * (count - 1); }
};
ChunkLayout chunk_layout(const TrainConfig& tc, int steps);

// Replaces the reward of a rollout (tests): called after every step with the step index, the
// state, the actions taken and the per-UAV reward row [env][uav] to overwrite (it holds the
// configured, unscaled reward as credited).
using RewardOverride =
    std::function<void(int step, const sim::BatchState&, const sim::BatchActions&, std::vector<float>& rewards)>;

// The rollout of this rank's environments.
class Rollout {
 public:
  // `envs` environments of `model` under `config` and `tc`, acting with `policy` (shares its
  // weights; it, `model` and `tc` outlive the rollout); `first_episode` is the index of this
  // rank's first environment in the whole batch.
  Rollout(const sim::Config& config, const sim::Model& model, const TrainConfig& tc, const policy::Policy& policy,
          int envs, int first_episode);
  ~Rollout();
  Rollout(const Rollout&) = delete;
  Rollout& operator=(const Rollout&) = delete;

  // Plays one batch in epoch `epoch` of the run seeded `seed`: environment e plays episode
  // episodes_done + first_episode + e (world seed episode_world_seed(seed, episode)), filling
  // the buffers; returns the environments' episode metrics. The parts run on their own
  // threads unless a reward override needs the whole batch each step.
  std::vector<sim::EpisodeAccumulator> play(int epoch, uint64_t episodes_done, uint64_t seed);

  // What the last play recorded (the update may change them in place).
  RolloutBuffers& buffers() { return buffers_; }
  const RolloutBuffers& buffers() const { return buffers_; }
  // Rows per step (environments x UAVs).
  size_t rows() const { return static_cast<size_t>(envs_) * num_uavs_; }
  // The scripted teacher and its labels of the last play (null without train.imitation).
  const Teacher* teacher() const { return teacher_.get(); }
  // Sets the reward override (tests; empty: none).
  void set_reward_override(RewardOverride f) { reward_override_ = std::move(f); }

 private:
  // First environment of rollout part p (p = parts: one past the last environment).
  int part_begin(int p) const { return static_cast<int>(static_cast<int64_t>(envs_) * p / parts_); }
  // Plays environments e0 .. e1 - 1 with `actor` (sized e1 - e0); see rollout.cpp.
  void roll(const Curriculum& plan, uint64_t episodes_done, uint64_t seed, int e0, int e1, policy::BatchActor& actor,
            std::vector<int>& sensed_by, std::vector<sim::EpisodeAccumulator>& acc);
  // Records the network inputs of step t of environments e0 .. e1 - 1 (with the previous move).
  void record_inputs(int t, int e0, int e1);
  // Records the adapted messages the actor heard at step t and the actions it took.
  void record_actions(int t, int e0, int e1, const policy::BatchActor& actor);
  // MAPPO: records the global state before step t and, at a chunk's first step, the actor's
  // LSTM states (before it acts).
  void record_critic_inputs(int t, int e0, int e1, const policy::BatchActor& actor);
  // MAPPO: records the log-probabilities of the actions the actor took at step t.
  void record_log_probs(int t, int e0, int e1, const policy::BatchActor& actor);

  const sim::Model& model_;
  const TrainConfig& tc_;
  const policy::Policy& policy_;
  // The reward's discount (the episodes' metrics).
  double discount_;
  // This rank's environments, its first episode index in the batch, UAVs and steps per episode.
  int envs_, first_episode_, num_uavs_, steps_;
  sim::BatchState state_;
  sim::BatchActions actions_;
  // Rollout parts (threads).
  int parts_;
  // Credit and bonuses of each step's reward.
  RewardShaper shaper_;
  // Each part's actor and scratch; a whole-batch actor for the reward override.
  std::vector<std::unique_ptr<policy::BatchActor>> actors_;
  std::vector<std::vector<int>> sensed_by_parts_;
  std::unique_ptr<policy::BatchActor> whole_actor_;
  RolloutBuffers buffers_;
  // The unscaled rewards of one step [env][uav].
  std::vector<float> step_rewards_;
  // Coverage before the step (agent credit of new targets).
  std::vector<uint8_t> covered_before_;
  RewardOverride reward_override_;
  // The scripted teacher (train.imitation; null without one).
  std::unique_ptr<Teacher> teacher_;
  // MAPPO: whether the rollout records for it, the chunks, and the global state's size (0
  // without a centralised critic).
  bool mappo_ = false;
  ChunkLayout chunks_;
  size_t global_state_size_ = 0;
};

}  // namespace isac::train
