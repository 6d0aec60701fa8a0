// Credit assignment and the shaping bonuses of the trainer's rollout.
#include "services/train/reward_shaping.hpp"

#include <algorithm>
#include <cmath>

namespace isac::train {

void credit_team(double team_reward, int num_uavs, float* row) {
  std::fill(row, row + num_uavs, static_cast<float>(team_reward));
}

void credit_own_links(sim::RewardMode mode, int num_uavs, int q_max, const double* sensed_snr_db,
                      const int* sensed_count, double threshold_db, float* row) {
  for (int m = 0; m < num_uavs; ++m) {
    row[m] = static_cast<float>(
        sim::reward_of(mode, &sensed_snr_db[static_cast<size_t>(m) * q_max], sensed_count[m], threshold_db));
  }
}

void credit_new_targets(int num_uavs, int num_targets, int q_max, const uint8_t* covered_before, const int* sensed_link,
                        const int* sensed_count, std::vector<int>& sensed_by, float* row) {
  sensed_by.assign(static_cast<size_t>(num_targets), 0);
  for (int m = 0; m < num_uavs; ++m) {
    for (int k = 0; k < sensed_count[m]; ++k) {
      const int target = sensed_link[static_cast<size_t>(m) * q_max + k] % num_targets;
      if (covered_before == nullptr || covered_before[target] == 0) ++sensed_by[target];
    }
  }
  for (int m = 0; m < num_uavs; ++m) {
    double share = 0;
    for (int k = 0; k < sensed_count[m]; ++k) {
      const int target = sensed_link[static_cast<size_t>(m) * q_max + k] % num_targets;
      if (covered_before == nullptr || covered_before[target] == 0) share += 1.0 / sensed_by[target];
    }
    row[m] = static_cast<float>(share);
  }
}

void add_comm_bonus(int num_uavs, const sim::LinkStatus* link_status, double bonus, bool to_team, float* row) {
  const int M = num_uavs;
  float team_bonus = 0;
  for (int m = 0; m < M; ++m) {
    int decoded = 0;
    for (int j = 0; j < M; ++j) decoded += j != m && link_status[m * M + j] == sim::LinkStatus::kDecoded;
    const float b = static_cast<float>(bonus * decoded / (M - 1));
    if (!to_team) row[m] += b;
    team_bonus += b;
  }
  if (to_team) {
    for (int m = 0; m < M; ++m) row[m] += team_bonus;
  }
}

NoveltyGrid::NoveltyGrid(double width_m, double height_m, double cell_m, int num_envs)
    : cell_m_(cell_m),
      cells_x_(std::max(1, static_cast<int>(std::ceil(width_m / cell_m)))),
      cells_y_(std::max(1, static_cast<int>(std::ceil(height_m / cell_m)))),
      cells_(static_cast<size_t>(cells_x_) * cells_y_),
      visited_(cells_ * static_cast<size_t>(num_envs), 0) {}

size_t NoveltyGrid::cell_of(const double* xyz) const {
  const int cx = std::clamp(static_cast<int>(xyz[0] / cell_m_), 0, cells_x_ - 1);
  const int cy = std::clamp(static_cast<int>(xyz[1] / cell_m_), 0, cells_y_ - 1);
  return static_cast<size_t>(cy) * cells_x_ + cx;
}

void NoveltyGrid::reset_env(int env, int num_uavs, const double* uav_xyz) {
  uint8_t* visited = &visited_[static_cast<size_t>(env) * cells_];
  std::fill(visited, visited + cells_, 0);
  for (int m = 0; m < num_uavs; ++m) visited[cell_of(&uav_xyz[static_cast<size_t>(m) * 3])] = 1;
}

void NoveltyGrid::add_bonus(int env, int num_uavs, const double* uav_xyz, double bonus, bool to_team, float* row) {
  uint8_t* visited = &visited_[static_cast<size_t>(env) * cells_];
  float team_bonus = 0;
  for (int m = 0; m < num_uavs; ++m) {
    uint8_t& v = visited[cell_of(&uav_xyz[static_cast<size_t>(m) * 3])];
    const float b = v ? 0.0f : static_cast<float>(bonus);
    v = 1;
    if (!to_team) row[m] += b;
    team_bonus += b;
  }
  if (to_team) {
    for (int m = 0; m < num_uavs; ++m) row[m] += team_bonus;
  }
}

RewardShaper::RewardShaper(const sim::Config& config, const sim::Model& model, const TrainConfig& train, int num_envs)
    : mode_(config.reward.mode),
      threshold_db_(config.sensing.threshold_db),
      num_uavs_(model.num_uavs),
      num_targets_(model.num_targets),
      q_max_(model.q_max),
      agent_credit_(train.credit == Credit::kAgent),
      count_new_(config.reward.mode == sim::RewardMode::kNewTargets),
      count_sensed_(config.reward.mode == sim::RewardMode::kSensedTargets),
      comm_to_team_(train.credit == Credit::kTeam || train.comm_bonus_team),
      novelty_bonus_(train.novelty_bonus),
      grid_(config.area.width_m, config.area.height_m, train.novelty_cell_m, train.novelty_bonus > 0 ? num_envs : 0) {}

void RewardShaper::reset_env(int env, const sim::BatchState& state) {
  if (novelty_bonus_ > 0) grid_.reset_env(env, num_uavs_, &state.uav_xyz[static_cast<size_t>(env) * num_uavs_ * 3]);
}

void RewardShaper::shape(int env, const sim::BatchState& state, const uint8_t* covered_before, double comm_bonus,
                         std::vector<int>& sensed_by, float* row, float* comm_row) {
  const size_t u0 = static_cast<size_t>(env) * num_uavs_;
  if (!agent_credit_) {
    credit_team(state.metrics[env].reward, num_uavs_, row);
  } else if (count_sensed_) {
    // Every target sensed this step, shared among the UAVs that sensed it.
    credit_new_targets(num_uavs_, num_targets_, q_max_, nullptr, &state.sensed_link[u0 * q_max_],
                       &state.sensed_count[u0], sensed_by, row);
  } else if (!count_new_) {
    credit_own_links(mode_, num_uavs_, q_max_, &state.sensed_snr_db[u0 * q_max_], &state.sensed_count[u0],
                     threshold_db_, row);
  } else {
    credit_new_targets(num_uavs_, num_targets_, q_max_, covered_before, &state.sensed_link[u0 * q_max_],
                       &state.sensed_count[u0], sensed_by, row);
  }
  const double* uav_xyz = &state.uav_xyz[u0 * 3];
  if (novelty_bonus_ > 0) grid_.add_bonus(env, num_uavs_, uav_xyz, novelty_bonus_, !agent_credit_, row);
  if (comm_bonus > 0) {
    float* target = comm_row ? comm_row : row;
    if (comm_row) std::fill(comm_row, comm_row + num_uavs_, 0.0f);
    add_comm_bonus(num_uavs_, &state.link_status[u0 * num_uavs_], comm_bonus, comm_to_team_, target);
  }
}

}  // namespace isac::train
