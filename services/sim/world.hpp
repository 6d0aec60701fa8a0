// World: the batched environment. A Model holds the immutable, derived parameters of a
// scenario (MuJoCo's mjModel); a BatchState holds N independent environments in flat,
// preallocated arrays (mjData, EnvPool-style). step(model, state, actions) moves every
// UAV, senses, evaluates the radio channel, forms the reward and builds the next
// observations and adapted messages, with no allocation. Each environment draws only from
// its own generator, reseeded per episode, so an episode depends on (config, seed) alone.
#pragma once

#include <cstdint>
#include <vector>

#include "services/sim/config.hpp"
#include "services/sim/radio.hpp"
#include "services/sim/rng.hpp"

namespace isac::sim {

// Number of move actions the policy chooses from.
inline constexpr int kNumMoves = 8;
// Extra move index: stay in place (used when an agent misses its deadline).
inline constexpr int kHoverMove = 8;
// Power index meaning "transmit nothing this step".
inline constexpr int kSilentPower = -1;
// Observation layout: [own x, own y] (area-normalised), then q_max sensed entries of
// kObsEntrySize values each; every reader uses these names, never bare offsets.
inline constexpr int kObsOwnX = 0;
inline constexpr int kObsOwnY = 1;
// Values before the first sensed entry.
inline constexpr int kObsHeaderSize = 2;
// Values per sensed entry of an observation: snr, target x, target y, BS x, BS y, valid.
inline constexpr int kObsEntrySize = 6;
// Offsets inside one sensed entry: SNR above threshold over observation.snr_scale_db; target
// and base-station position (area-normalised); 1 when the entry holds a link, else 0.
inline constexpr int kEntrySnr = 0;
inline constexpr int kEntryTargetX = 1;
inline constexpr int kEntryTargetY = 2;
inline constexpr int kEntryBsX = 3;
inline constexpr int kEntryBsY = 4;
inline constexpr int kEntryValid = 5;
// Offset of sensed entry `e` in an observation.
inline constexpr int obs_entry_offset(int e) { return kObsHeaderSize + kObsEntrySize * e; }
// Adapted message layout (model.adapted_size = s + 2): the s message values, then the link
// status (a LinkStatus), then the sender's UAV index.
inline constexpr int adapted_status_offset(int message_size) { return message_size; }
inline constexpr int adapted_sender_offset(int message_size) { return message_size + 1; }
// Values per adapted message for messages of `message_size`.
inline constexpr int adapted_size_of(int message_size) { return message_size + 2; }

// Seed of the world generator for episode `episode` of a run seeded with `seed`; the same
// in `isac eval`, training and the twin, so an episode never depends on how it was batched.
inline uint64_t episode_world_seed(uint64_t seed, uint64_t episode) { return derive_seed(seed, episode, 0, 0xE0); }
// Seed of UAV `uav`'s own action-sampling generator in that episode.
inline uint64_t agent_seed(uint64_t seed, uint64_t episode, uint64_t uav) {
  return derive_seed(seed, episode, uav, 0xA0);
}

// Seed of target `target`'s own motion generator (random waypoint) in the episode whose
// world generator is seeded `episode_seed`: targets move without drawing from the world's
// stream, so static and moving episodes share every other draw.
inline uint64_t target_motion_seed(uint64_t episode_seed, uint64_t target) {
  return derive_seed(episode_seed, target, 0, 0x7A);
}

// Immutable, derived parameters of one scenario.
struct Model {
  // The validated config it was built from.
  Config config;
  // M UAVs, K base stations, q targets, q_max resolution limit, s message size, P powers.
  int num_uavs = 0, num_bs = 0, num_targets = 0, q_max = 0, message_size = 0, num_powers = 0;
  // Length of one observation: 2 + 6 q_max.
  int obs_size = 0;
  // Length of one adapted message: s + 2 (message, status, sender index).
  int adapted_size = 0;
  // Adapted messages per receiver: M - 1, or comm.max_received_messages when that is set
  // and smaller (then the strongest by SINR, in rank order).
  int num_message_slots = 0;
  // Distance-independent sensing budget without RCS, dB.
  double sensing_budget_db = 0;
  // Sensing threshold, linear.
  double threshold_lin = 0;
  // Displacement per step of each move (m), and of kHoverMove (0).
  double move_dx_m[kNumMoves + 1] = {}, move_dy_m[kNumMoves + 1] = {};
  // Radio tables for M UAVs.
  RadioModel radio;
  // Cumulative shares of the target models, for drawing a model per target.
  std::vector<double> model_cumulative_share;
  // Where targets are placed and move (targets.area_m, else the whole area).
  TargetArea target_area;
  // True when targets move (targets.motion = random_waypoint).
  bool targets_move = false;
};

// Builds the derived model of a config.
Model make_model(const Config& config);

// Per-step, per-environment results.
struct StepMetrics {
  // Team reward of this step under the configured reward mode.
  double reward = 0;
  // Eq. 1 literally: sum of SNR (dB) over sensed links.
  double reward_db_sum = 0;
  // Share of targets sensed by at least one UAV at this step.
  double instant_coverage = 0;
  // Share of targets sensed at least once since the episode began.
  double episode_coverage = 0;
  // Messages transmitted (ordered pairs with a transmitting sender) and their outcomes.
  int transmitted = 0, decoded = 0, detected = 0, lost = 0;
  // Number of sensed links, all UAVs together.
  int sensed_links = 0;
  // Targets sensed for the first time in the episode at this step.
  int new_targets = 0;
};

// N environments' mutable state and outputs, all preallocated by make_batch_state.
struct BatchState {
  int num_envs = 0;
  // Steps taken in the current episode, per environment.
  std::vector<int> step;
  // True when the environment's episode has reached max_steps.
  std::vector<uint8_t> done;
  // Generator of each environment.
  std::vector<Rng> rng;

  // UAV positions [env][uav][x, y, z] (m).
  std::vector<double> uav_xyz;
  // Target positions [env][target][x, y, z] (m) and random-waypoint goals [env][target][x, y].
  std::vector<double> target_xyz, target_waypoint_xy;
  // Random waypoint only (empty for static targets), [env][target]: the speed of the current
  // leg (m/s), the pause still to wait at the waypoint reached (s), and each target's own
  // generator (seeded with target_motion_seed at reset).
  std::vector<double> target_speed_mps, target_pause_s;
  std::vector<Rng> target_rng;
  // Target model index [env][target].
  std::vector<int> target_model;
  // Target RCS drawn this step [env][target] (dBsm).
  std::vector<double> target_rcs_dbsm;
  // Linear SNR factor of (BS k, target i) without the UAV leg: 10^((budget - 20 log10 d_ki)/10),
  // [env][bs][target]; recomputed when targets move.
  std::vector<double> bs_target_gain;
  // Whether each target was sensed at least once this episode [env][target].
  std::vector<uint8_t> covered;

  // Sensed links of each UAV in rank order [env][uav][q_max] as bs * q + target (-1 = none),
  // their SNR in dB, and their count [env][uav].
  std::vector<int> sensed_link;
  std::vector<double> sensed_snr_db;
  std::vector<int> sensed_count;
  // Whether each target is sensed by some UAV at this step [env][target].
  std::vector<uint8_t> target_sensed_now;

  // Transmit power this step [env][uav] (dBm), and whether each UAV transmitted.
  std::vector<double> tx_power_dbm;
  std::vector<uint8_t> transmits;
  // Radio results [env][tx][rx]: SINR (dB), status, and the shadowing drawn (dB).
  std::vector<double> sinr_db, shadowing_db;
  std::vector<LinkStatus> link_status;

  // Observation of each UAV [env][uav][obs_size].
  std::vector<float> obs;
  // Adapted messages at each receiver [env][rx][slot][s + 2]: model.num_message_slots slots,
  // the senders j != rx in order, or (comm.max_received_messages) the strongest in rank order.
  std::vector<float> adapted;
  // Metrics of the last step (or of the reset) per environment.
  std::vector<StepMetrics> metrics;

  // Scratch, per environment, so that step_env may run on several environments at once and
  // threads stepping different environments share nothing. Sensing [env][K q + 5 q]
  // (sensing_scratch_layout) and radio [env][radio_scratch_doubles(M)].
  std::vector<double> scratch_snr;
  std::vector<double> scratch_rx_mw;
  // Senders ranked by SINR at one receiver [env][M] (only with comm.max_received_messages).
  std::vector<int> scratch_senders;
  // Observations [env][q_max]: the target of each of one UAV's links.
  std::vector<int> scratch_obs_targets;
  // Observations [env][target]: whether the UAV being observed has an entry for the target
  // yet; all 0 between calls.
  std::vector<uint8_t> scratch_listed_targets;
};

// Allocates every buffer of a batch of `num_envs` environments, as the table of
// batch_buffers.hpp lists them; first refuses (ConfigError, memory_budget.hpp) a batch whose
// arrays would not fit in the memory this process may use.
BatchState make_batch_state(const Model& model, int num_envs);

// Actions of a batch, [env][uav]: move in [0, 8] (8 = hover), power index in [-1, P) (-1 =
// silent), and the message each UAV sends [env][uav][s].
struct BatchActions {
  std::vector<int> move;
  std::vector<int> power;
  std::vector<float> message;
};

// Allocates actions for a batch (all hover, silent, zero messages).
BatchActions make_batch_actions(const Model& model, int num_envs);

// Starts a new episode in environment `env`, its generator reseeded with `episode_seed`:
// places targets and UAVs, draws RCS, senses, and builds the first observations. Before the
// first step no message has been sent, so every adapted message is [eps, -1, j].
void reset_env(const Model& model, BatchState& state, int env, uint64_t episode_seed);

// Resets every environment e with episode_world_seed(seed, e).
void reset_all(const Model& model, BatchState& state, uint64_t seed);

// Advances every environment by one step. Environments whose episode is done are skipped.
// Out-of-range actions throw std::invalid_argument naming the env, UAV and allowed range.
void step(const Model& model, BatchState& state, const BatchActions& actions);

// Advances one environment by one step (what step() does for each environment). Calls on
// different environments touch disjoint parts of `state` and may run concurrently.
void step_env(const Model& model, BatchState& state, const BatchActions& actions, int env);

// Seconds spent in each part of step_env, summed over the env-steps it was passed to.
struct StepProfile {
  // Action checks, the UAVs' moves, and the moving targets' moves with their BS-target gains.
  double move_s = 0;
  // RCS draws, the sensing links, the resolution limit and the sensing metrics.
  double sensing_s = 0;
  // Shadowing draws, SINR and status of every ordered pair, the message metrics.
  double radio_s = 0;
  // The adapted messages (the noise of those not decoded).
  double messages_s = 0;
  // The observations.
  double observations_s = 0;
  // Env-steps timed.
  long env_steps = 0;
};

// step_env with each part timed into `profile` (the bench path; step_env has no timers).
void step_env_profiled(const Model& model, BatchState& state, const BatchActions& actions, int env,
                       StepProfile& profile);

// Reward of one UAV's sensed links' SNRs (dB) under a link-summing `mode`, with the sensing
// threshold; 0 for kNewTargets, which is a team quantity (StepMetrics::new_targets).
double reward_of(RewardMode mode, const double* snr_db, int count, double threshold_db);

}  // namespace isac::sim
