// Policy: the learned swarm controller without Torch in its interface. A Policy is the
// shared network weights (fresh or from a checkpoint); a BatchActor acts for every UAV of
// N environments in one no-autograd forward (rollouts, `isac eval`); a UavActor is one
// UAV's decentralised controller (batch 1, for agent processes). Both keep LSTM states per
// agent, zeroed at episode start, and sample actions with sim::Rng generators seeded by
// sim::agent_seed(seed, episode, uav), first the move then the power, from the softmax of
// the logits computed in double. The same weights, seeds and inputs give the same actions.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agents/policy/policy_config.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/rng.hpp"
#include "services/sim/world.hpp"

namespace isac::policy {

// Shared network weights (copies share the same weights).
class Policy {
 public:
  // Torch-side state (defined in network.hpp's translation units).
  struct Impl;
  // Fresh weights for `config`'s scenario and policy section, drawn from `init_seed`.
  Policy(const sim::Config& config, uint64_t init_seed);
  // Loads the weights of a checkpoint written by the trainer; throws std::runtime_error.
  static Policy load(const std::string& checkpoint_path);
  // Network sizes.
  const PolicyConfig& config() const;
  // The scenario JSON the weights were trained with (the constructor's config when fresh).
  const nlohmann::json& trained_config() const;
  // Number of scalar parameters.
  int64_t num_parameters() const;
  // Throws std::invalid_argument when the weights cannot drive `model` (obs size, s, P).
  void check_compatible(const sim::Model& model) const;
  // The Torch side (for the trainer).
  const std::shared_ptr<Impl>& impl() const { return impl_; }
  // Wraps a Torch-side state.
  explicit Policy(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

 private:
  std::shared_ptr<Impl> impl_;
};

// Acts for all M UAVs of N environments with one forward per step, no autograd.
class BatchActor {
 public:
  BatchActor(const Policy& policy, const sim::Model& model, int num_envs, CommMode comm = CommMode::kChannel,
             PowerMode power = PowerMode::kLearned);
  ~BatchActor();
  BatchActor(const BatchActor&) = delete;
  BatchActor& operator=(const BatchActor&) = delete;

  // Starts an episode in `env`: zero LSTM states, generators seeded agent_seed(seed, episode, m).
  void reset_env(int env, uint64_t seed, uint64_t episode);
  // Decides for every environment from state.obs and state.adapted; writes actions.move,
  // actions.power and actions.message for all N * M UAVs. With `first_env`, this actor's N
  // environments are environments first_env .. first_env + N - 1 of a larger batch (its
  // other rows are left alone, so actors of disjoint parts may act concurrently).
  void act(const sim::BatchState& state, sim::BatchActions& actions, int first_env = 0);

  // What the network hears from the next act() on (the training curriculum switches it).
  void set_comm(CommMode comm) { comm_ = comm; }
  // How actions are taken from the next act() on (default: sampled).
  void set_action_mode(ActionMode mode) { actions_ = mode; }
  // Overrides the previous move of row `row` (env × M + uav of this actor) after act(): the
  // move that was flown when it is not the sampled one (a teacher's, in behaviour cloning).
  void set_previous_move(int row, int move);
  // Adapted messages given to the network at the last act() (after the comm mode),
  // [env][uav][M - 1][adapted_size_of(s)].
  const std::vector<float>& last_adapted() const { return adapted_; }
  // Move probabilities [env][uav][8], power probabilities [env][uav][P], values [env][uav] of the last act().
  const std::vector<double>& last_move_probs() const { return move_probs_; }
  const std::vector<double>& last_power_probs() const { return power_probs_; }
  const std::vector<float>& last_values() const { return values_; }
  // Copies the LSTM states of the N * M rows as they are now (before the next act()): obs_h,
  // obs_c [row][s], msg_h, msg_c [row][slots][s] (what the trainer's recurrent chunks start from).
  void copy_lstm_states(float* obs_h, float* obs_c, float* msg_h, float* msg_c) const;

 private:
  // The network and the LSTM states of the N * M rows.
  struct Core;
  std::unique_ptr<Core> core_;
  // Sizes: environments, UAVs, message slots (M - 1), s, P, observation.
  int num_envs_, num_uavs_, slots_, message_size_, num_powers_, obs_size_;
  CommMode comm_;
  PowerMode power_;
  ActionMode actions_ = ActionMode::kSampled;
  // One sampling generator per UAV row.
  std::vector<sim::Rng> rngs_;
  // Whether each environment has sent messages this episode (for CommMode::kPerfect).
  std::vector<uint8_t> has_previous_;
  // Per-step buffers: network inputs, head logits, outgoing and previous messages, values.
  std::vector<float> adapted_, logits_, messages_, previous_messages_, values_;
  std::vector<double> move_probs_, power_probs_;
};

// One UAV's decision.
struct UavDecision {
  // Move index in [0, 8), power index in [0, P).
  int move = 0, power = 0;
  // The outgoing message (s floats).
  std::vector<float> message;
  // Value estimate.
  double value = 0;
  // Probabilities the actions were drawn from.
  std::vector<double> move_probs, power_probs;
};

// One UAV's controller (batch 1): what an agent process runs.
class UavActor {
 public:
  // For a swarm of `num_uavs` UAVs with `num_slots` message slots (-1: M - 1, the twin's).
  UavActor(const Policy& policy, int num_uavs, PowerMode power = PowerMode::kLearned, int num_slots = -1);
  ~UavActor();
  UavActor(const UavActor&) = delete;
  UavActor& operator=(const UavActor&) = delete;
  // Starts an episode as UAV `uav`: zero states, generator seeded agent_seed(seed, episode, uav).
  void reset(uint64_t seed, uint64_t episode, int uav);
  // Decides from the UAV's observation (obs_size floats) and adapted messages ((M - 1)(s + 2) floats).
  UavDecision act(const float* obs, const float* adapted);
  // How actions are taken from the next act() on (default: sampled).
  void set_action_mode(ActionMode mode) { actions_ = mode; }

 private:
  // The network and this UAV's LSTM states.
  struct Core;
  std::unique_ptr<Core> core_;
  int num_powers_, message_size_;
  PowerMode power_;
  ActionMode actions_ = ActionMode::kSampled;
  // This UAV's sampling generator.
  sim::Rng rng_;
  // Per-step buffers: head logits and the outgoing message.
  std::vector<float> logits_, message_;
};

// The controllers of several UAVs of one agent process, advanced by one forward over all of
// them per step (an agent serving a range of UAVs). Each UAV has its own row: LSTM states,
// previous move and generator, so it decides as a UavActor would from the same inputs and
// seeds (the batched products may round the last float bits differently from batch 1).
class UavGroupActor {
 public:
  // For a swarm of `num_uavs` UAVs with `num_slots` message slots (-1: M - 1, the twin's).
  UavGroupActor(const Policy& policy, int num_uavs, PowerMode power = PowerMode::kLearned, int num_slots = -1);
  ~UavGroupActor();
  UavGroupActor(const UavGroupActor&) = delete;
  UavGroupActor& operator=(const UavGroupActor&) = delete;
  // Starts an episode for UAV `uav` (a UAV not seen before gets a row): zero states, no
  // previous move, generator seeded agent_seed(seed, episode, uav).
  void reset(uint64_t seed, uint64_t episode, int uav);
  // Decides for the distinct UAVs `uavs` (each reset before): uavs[i]'s observation at
  // obs + i * obs_size, its adapted messages at adapted + i * slots * (s + 2); writes
  // decisions[i]. One forward over all rows; rows not in `uavs` keep their states.
  void act(std::span<const int> uavs, const float* obs, const float* adapted, std::vector<UavDecision>& decisions);
  // How actions are taken from the next act() on (default: sampled).
  void set_action_mode(ActionMode mode) { actions_ = mode; }
  // UAVs with a row, in row order.
  const std::vector<int>& uavs() const { return row_uav_; }

 private:
  // The network and the LSTM states of the rows.
  struct Core;
  std::unique_ptr<Core> core_;
  int num_powers_, message_size_, obs_size_, slots_, adapted_size_;
  PowerMode power_;
  ActionMode actions_ = ActionMode::kSampled;
  // Row of each UAV, UAV of each row, and each row's generator.
  std::map<int, int> row_of_;
  std::vector<int> row_uav_;
  std::vector<sim::Rng> rngs_;
  // Inputs in row order (when `uavs` is not every row in order), head logits, messages.
  std::vector<float> obs_rows_, adapted_rows_, logits_, messages_;
};

// Called after each finished episode with (episode index, its result).
using EpisodeCallback = std::function<void(int, const sim::EpisodeResult&)>;

// Plays `episodes` episodes of the learned swarm, up to `max_envs` at a time, on
// sim::run_batched_episodes (services/sim/runner.hpp); episode e uses the world seed episode_world_seed(seed, e)
// and agent seeds agent_seed(seed, e, m).
std::vector<sim::EpisodeResult> run_policy_episodes(const sim::Model& model, const Policy& policy, CommMode comm,
                                                    PowerMode power, int episodes, uint64_t seed, int max_envs = 16,
                                                    const EpisodeCallback& on_episode = {},
                                                    ActionMode actions = ActionMode::kSampled);

}  // namespace isac::policy
