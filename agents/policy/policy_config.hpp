// Policy config: the validated "policy" section of a scenario (network sizes, attention
// heads) and the execution modes of the ablations (communication channel / none / perfect,
// learned / maximum power). No Torch: the CLI and the agents include this freely.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "services/sim/config.hpp"
#include "services/sim/rng.hpp"
#include "services/sim/world.hpp"

namespace isac::policy {

// Sizes of the Algorithm 1 network; everything but num_uavs fixes the weight shapes.
struct PolicyConfig {
  // Observation length 2 + 6 q_max.
  int obs_size = 0;
  // Message size s (= embedding size of every token).
  int message_size = 24;
  // Number of power levels P.
  int num_powers = 4;
  // Swarm size M the network was configured for (only used for the default head count).
  int num_uavs = 5;
  // Attention heads; always divides message_size.
  int num_heads = 6;
  // Width of the hidden layer of the 2-layer message decoder.
  int decoder_hidden = 64;
  // Whether the observation encoder also gets the UAV's previous move (one-hot, 8 floats;
  // all zero at the first step). Off in the paper's network.
  bool previous_move = false;
  // Steps of an episode when the encoder also gets the step fraction t / episode_steps (one
  // float, policy.step_fraction); 0: off (the paper's network).
  int step_fraction_steps = 0;
  // Whether the encoder also gets the one-hot of the UAV's index (num_uavs floats,
  // policy.uav_index): the agent id of shared-parameter MARL. Off in the paper's network;
  // a policy with it drives swarms of num_uavs UAVs only.
  bool uav_index = false;
  // Length of the observation encoder's input.
  int input_size() const {
    return obs_size + (previous_move ? kPreviousMoveSize : 0) + (step_fraction_steps > 0 ? 1 : 0) +
           (uav_index ? num_uavs : 0);
  }
  static constexpr int kPreviousMoveSize = sim::kNumMoves;
};

// What a row's encoder input holds besides the observation: the UAV's previous move (-1:
// none), the episode step it acts in (0 at the first) and its index in the swarm.
struct InputContext {
  int previous_move = -1;
  int step = 0;
  int uav = 0;
};

// Layout of the fused head output of a row, [moves | powers | value]: where the power logits
// and the value start, and its width, for P = `num_powers` power levels.
inline constexpr int kHeadPowerOffset = sim::kNumMoves;
inline constexpr int head_value_offset(int num_powers) { return kHeadPowerOffset + num_powers; }
inline constexpr int head_width(int num_powers) { return head_value_offset(num_powers) + 1; }

// Writes one row of the observation encoder's input: the observation (obs_size floats), then
// with config.previous_move the one-hot of the previous move (-1: none, all zero), with
// step_fraction_steps > 0 the step fraction min(1, step / step_fraction_steps), with uav_index
// the one-hot of the UAV's index.
void write_input_row(const PolicyConfig& config, const float* obs, const InputContext& context, float* out);

// Default head count: the largest divisor of s that is <= M + 1 (the paper's M + 1 heads
// whenever M + 1 divides s, e.g. 6 heads for s = 24, M = 5).
int default_num_heads(int message_size, int num_uavs);

// Reads and validates config.policy (keys: heads, decoder_hidden, previous_move, step_fraction,
// uav_index; unknown keys rejected)
// against the scenario; throws sim::ConfigError naming the key.
PolicyConfig parse_policy_config(const sim::Config& config);

// The policy config as the JSON object stored in checkpoints.
nlohmann::json policy_config_json(const PolicyConfig& config);

// What receivers are given as the adapted messages of the other UAVs.
enum class CommMode {
  // The world's channel: decoded messages, or noise with status detected / lost.
  kChannel,
  // No communication: every message zeroed, with status lost.
  kNone,
  // Perfect communication: every previous message decoded.
  kPerfect,
};

// How the transmit power is chosen.
enum class PowerMode {
  // Sampled from pi_pow.
  kLearned,
  // Always the highest power level.
  kMax,
};

// How an action is taken from the heads' probabilities.
enum class ActionMode {
  // Drawn from them (the paper, and the default everywhere).
  kSampled,
  // The most probable (deterministic execution); the draws are still made, so the generators
  // stay in step with a sampling run.
  kArgmax,
};

// "sampled" | "argmax"; throws std::invalid_argument otherwise.
ActionMode parse_action_mode(const std::string& name);
std::string action_mode_name(ActionMode mode);

// One draw from `probs` with `rng` (always made), and the action `mode` takes: that draw, or
// the most probable index (the lowest on ties).
int choose_action(const double* probs, int n, sim::Rng& rng, ActionMode mode);

// "channel" | "none" | "perfect"; throws std::invalid_argument otherwise.
CommMode parse_comm_mode(const std::string& name);
// "learned" | "max"; throws std::invalid_argument otherwise.
PowerMode parse_power_mode(const std::string& name);
// Names of the modes, as parsed.
std::string comm_mode_name(CommMode mode);
std::string power_mode_name(PowerMode mode);

// Rewrites the adapted messages of one receiver (`num_slots` entries of s + 2 floats, each
// naming its sender: model.num_message_slots) for `mode`. `previous_messages` holds the M messages
// [uav][s] sent at the previous step, or is null before the first step (then kPerfect
// leaves the world's "nothing sent yet" messages alone).
void apply_comm_mode(CommMode mode, int num_slots, int message_size, const float* previous_messages, float* adapted);

// Softmax of `n` logits, in double (the same on every platform for the same logits).
void softmax(const float* logits, int n, double* probs);

// Draws an index from `probs` (summing to 1) with one uniform draw of `rng`.
int sample_categorical(const double* probs, int n, sim::Rng& rng);

}  // namespace isac::policy
