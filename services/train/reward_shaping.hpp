// Reward shaping of the trainer (no Torch): who is credited with the world's reward and the
// optional exploration (novelty) and communication bonuses, all in unscaled reward units.
// Each function writes or adds to the reward row [uav] of ONE environment after a step, from
// that environment's slices of sim::BatchState; environments never meet, so rows of
// different environments may be shaped concurrently.
#pragma once

#include <cstdint>
#include <vector>

#include "services/sim/config.hpp"
#include "services/sim/world.hpp"
#include "services/train/train_config.hpp"

namespace isac::train {

// Team credit: every UAV gets the environment's team reward.
void credit_team(double team_reward, int num_uavs, float* row);

// Agent credit for the per-link reward modes: UAV m gets the reward of its own sensed links
// (sensed_snr_db [uav][q_max], sensed_count [uav] of the environment).
void credit_own_links(sim::RewardMode mode, int num_uavs, int q_max, const double* sensed_snr_db,
                      const int* sensed_count, double threshold_db, float* row);

// Agent credit for new_targets: UAV m gets 1/k for every target not covered before the step
// (covered_before [target]) that it and k - 1 other UAVs sensed in this step (sensed_link
// [uav][q_max] as bs * q + target, sensed_count [uav]). `sensed_by` is scratch of
// num_targets counters. The shares sum to the number of newly covered targets. With
// covered_before null every sensed target counts (the sensed_targets reward).
void credit_new_targets(int num_uavs, int num_targets, int q_max, const uint8_t* covered_before, const int* sensed_link,
                        const int* sensed_count, std::vector<int>& sensed_by, float* row);

// Communication bonus: UAV m earns bonus x (its messages of the step decoded) / (M - 1), from
// link_status [tx][rx] of the environment; added to its own row entry, or, with `to_team`,
// the sum over UAVs added to every entry.
void add_comm_bonus(int num_uavs, const sim::LinkStatus* link_status, double bonus, bool to_team, float* row);

// The novelty grid: the area cut into cell_m x cell_m cells (the last ones clipped), and per
// environment the cells any of its UAVs has visited this episode.
class NoveltyGrid {
 public:
  // A grid over width_m x height_m for num_envs environments (at least one cell each way).
  NoveltyGrid(double width_m, double height_m, double cell_m, int num_envs);
  // Cells along x and y.
  int cells_x() const { return cells_x_; }
  int cells_y() const { return cells_y_; }
  // Cell index (y * cells_x + x) of a position, clamped into the grid.
  size_t cell_of(const double* xyz) const;
  // Starts an episode of environment `env`: only the cells of the UAVs' positions
  // (uav_xyz [uav][x, y, z]) are visited.
  void reset_env(int env, int num_uavs, const double* uav_xyz);
  // Marks the UAVs' cells visited, a UAV entering an unvisited cell earning `bonus`: added to
  // its own row entry, or, with `to_team`, the sum over UAVs added to every entry.
  void add_bonus(int env, int num_uavs, const double* uav_xyz, double bonus, bool to_team, float* row);

 private:
  double cell_m_;
  int cells_x_, cells_y_;
  size_t cells_;
  std::vector<uint8_t> visited_;
};

// What the rollout credits each UAV with at a step: the credited world reward plus the
// bonuses of the config, or the comm bonus apart (comm_bonus_power_only).
class RewardShaper {
 public:
  // For `num_envs` environments of `model` played under `config` and `train`.
  RewardShaper(const sim::Config& config, const sim::Model& model, const TrainConfig& train, int num_envs);
  // Whether the shaper needs the coverage flags of before each step (agent credit of new targets).
  bool needs_covered_before() const { return agent_credit_ && count_new_; }
  // Starts the episode of environment `env` (the novelty grid).
  void reset_env(int env, const sim::BatchState& state);
  // The reward row [uav] of environment `env` after a step: the credited reward, plus the
  // novelty bonus, plus comm_bonus (this epoch's), which goes to comm_row instead (zeroed
  // first) when comm_row is not null. covered_before holds the environment's coverage flags
  // [target] of before the step (read only when needs_covered_before()); sensed_by is scratch.
  // Environments' calls touch disjoint state, so they may run concurrently.
  void shape(int env, const sim::BatchState& state, const uint8_t* covered_before, double comm_bonus,
             std::vector<int>& sensed_by, float* row, float* comm_row);

 private:
  sim::RewardMode mode_;
  double threshold_db_;
  int num_uavs_, num_targets_, q_max_;
  bool agent_credit_, count_new_, count_sensed_, comm_to_team_;
  double novelty_bonus_;
  NoveltyGrid grid_;
};

}  // namespace isac::train
