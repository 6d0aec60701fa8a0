// The EpochStats field table and the log formats it drives.
#include "services/train/epoch_stats.hpp"

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace isac::train {

const std::vector<EpochStatsField>& epoch_stats_fields() {
  using S = EpochStats;
  using C = EpochCombine;
  static const std::vector<EpochStatsField> fields{
      {"epoch", &S::epoch, "%d", C::kEpoch},
      {"episodes", &S::episodes, "%d", C::kSum},
      {"updates", &S::updates, "%d", C::kSum},
      {"coverage", &S::coverage, "%.6f", C::kMean},
      {"instant_coverage", &S::instant_coverage, "%.6f", C::kMean},
      {"discounted_reward", &S::discounted_reward, "%.6f", C::kMean},
      {"efficiency", &S::efficiency, "%.6f", C::kMean},
      {"policy_loss", &S::policy_loss, "%.6g", C::kMean},
      {"value_loss", &S::value_loss, "%.6g", C::kMean},
      {"entropy", &S::entropy, "%.6g", C::kMean},
      {"total_loss", &S::total_loss, "%.6g", C::kMean},
      {"grad_norm", &S::grad_norm, "%.6g", C::kMean},
      {"env_steps", &S::env_steps, "%ld", C::kSum},
      {"seconds", &S::seconds, "%.4f", C::kEpoch},
      {"rollout_seconds", &S::rollout_seconds, "%.4f", C::kSum},
      {"update_seconds", &S::update_seconds, "%.4f", C::kSum},
      {"env_steps_per_s", &S::env_steps_per_s, "%.1f", C::kEpoch},
      {"allreduce_ms", &S::allreduce_ms, "%.3f", C::kMean},
      {"allreduce_wait_ms", &S::allreduce_wait_ms, "%.3f", C::kMean},
      {"imitation_loss", &S::imitation_loss, "%.6g", C::kMean},
      {"teacher_agreement", &S::teacher_agreement, "%.6f", C::kMean},
  };
  return fields;
}

nlohmann::json epoch_stats_json(const EpochStats& s) {
  nlohmann::json j = nlohmann::json::object();
  for (const EpochStatsField& f : epoch_stats_fields()) {
    std::visit([&](auto member) { j[f.name] = s.*member; }, f.member);
  }
  return j;
}

std::string epoch_stats_csv_header() {
  std::string header;
  for (const EpochStatsField& f : epoch_stats_fields()) {
    if (!header.empty()) header += ',';
    header += f.name;
  }
  return header;
}

std::string epoch_stats_csv_row(const EpochStats& s) {
  std::string row;
  for (const EpochStatsField& f : epoch_stats_fields()) {
    char cell[64];
    std::visit([&](auto member) { std::snprintf(cell, sizeof cell, f.csv_format, s.*member); }, f.member);
    if (!row.empty()) row += ",";
    row += cell;
  }
  return row;
}

EpochStats epoch_stats_from_json(const nlohmann::json& j) {
  EpochStats s;
  for (const EpochStatsField& f : epoch_stats_fields()) {
    if (!j.contains(f.name)) continue;
    std::visit([&](auto member) { j.at(f.name).get_to(s.*member); }, f.member);
  }
  return s;
}

EpochStats epoch_stats_from_csv_row(const std::string& row) {
  std::vector<std::string> cells;
  std::stringstream in(row);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  const auto& fields = epoch_stats_fields();
  if (cells.size() != fields.size()) {
    std::string message = "epoch log row \"";
    message += row;
    message += "\": expected ";
    message += std::to_string(fields.size());
    message += " cells, got ";
    message += std::to_string(cells.size());
    throw std::invalid_argument(message);
  }
  EpochStats s;
  for (size_t i = 0; i < fields.size(); ++i) {
    std::visit(
        [&](auto member) {
          using T = std::remove_reference_t<decltype(s.*member)>;
          s.*member = static_cast<T>(std::strtod(cells[i].c_str(), nullptr));
        },
        fields[i].member);
  }
  return s;
}

void add_update_stats(const EpochStats& update, int updates, EpochStats& epoch) {
  for (const EpochStatsField& f : epoch_stats_fields()) {
    std::visit(
        [&](auto member) {
          if (f.combine == EpochCombine::kSum) epoch.*member += update.*member;
          if (f.combine == EpochCombine::kMean) epoch.*member += update.*member / updates;
        },
        f.member);
  }
}

}  // namespace isac::train
