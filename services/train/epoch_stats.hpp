// What an epoch of training did (no Torch): the EpochStats struct and ONE table of its
// fields (name, member, CSV format, how updates combine into an epoch) that drives the
// JSONL log line, the CSV header and row, reading them back, and run_epoch's sums.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::train {

// What one epoch (or one update) did, averaged over its episodes and updates.
struct EpochStats {
  // 1-based index of the finished epoch.
  int epoch = 0;
  // Episodes played and updates taken.
  int episodes = 0, updates = 0;
  // Means over the epoch's training episodes (fractions in [0, 1]; reward unscaled).
  double coverage = 0, instant_coverage = 0, discounted_reward = 0, efficiency = 0;
  // Mean loss terms over the updates: policy term, value term (before beta), entropy per
  // agent and step (moves + powers, nats), total loss, gradient norm before clipping.
  double policy_loss = 0, value_loss = 0, entropy = 0, total_loss = 0, grad_norm = 0;
  // Environment steps (one step of one environment with all its UAVs).
  long env_steps = 0;
  // Wall time of the whole, of the rollouts and of the updates (s), and the throughput.
  double seconds = 0, rollout_seconds = 0, update_seconds = 0, env_steps_per_s = 0;
  // Mean milliseconds per update of the gradient all-reduce over the ranks, and of waiting
  // before it for the slowest rank to finish its rollout and backward (0 in one process).
  double allreduce_ms = 0, allreduce_wait_ms = 0;
  // With a teacher (train.imitation): the mean cross-entropy of the policy's move head to
  // the teacher's moves (nats), and the share of sampled moves equal to the teacher's.
  double imitation_loss = 0, teacher_agreement = 0;
};

// How an epoch's value of a field comes from its updates' values.
enum class EpochCombine {
  // The sum over the updates.
  kSum,
  // The mean over the updates.
  kMean,
  // Set by the epoch itself (its index, its wall time, the throughput).
  kEpoch,
};

// One field of EpochStats.
struct EpochStatsField {
  // Name in the logs (the CSV column and the JSON key).
  const char* name;
  // The member.
  std::variant<int EpochStats::*, long EpochStats::*, double EpochStats::*> member;
  // printf format of its CSV cell.
  const char* csv_format;
  // How an epoch combines its updates' values.
  EpochCombine combine;
};

// Every field, in the order of the CSV columns.
const std::vector<EpochStatsField>& epoch_stats_fields();

// The stats as a JSON object (the JSONL log line), and the CSV header and row.
nlohmann::json epoch_stats_json(const EpochStats& s);
std::string epoch_stats_csv_header();
std::string epoch_stats_csv_row(const EpochStats& s);
// Reads back a JSON log line or a CSV row (fields missing from the JSON stay 0; a row with
// another number of cells throws std::invalid_argument naming it).
EpochStats epoch_stats_from_json(const nlohmann::json& j);
EpochStats epoch_stats_from_csv_row(const std::string& row);
// Adds one update's stats to an epoch's of `updates` updates (sums and means; kEpoch fields
// are left to the caller).
void add_update_stats(const EpochStats& update, int updates, EpochStats& epoch);

}  // namespace isac::train
