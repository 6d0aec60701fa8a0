#include "services/sim/episode_stats.hpp"

#include <cmath>

namespace isac::sim {

void EpisodeAccumulator::add(const StepMetrics& m) {
  r_.discounted_reward += weight_ * m.reward;
  weight_ *= discount_;
  r_.total_reward += m.reward;
  r_.total_reward_db_sum += m.reward_db_sum;
  r_.coverage = m.episode_coverage;
  instant_sum_ += m.instant_coverage;
  r_.transmitted += m.transmitted;
  r_.decoded += m.decoded;
  r_.detected += m.detected;
  r_.lost += m.lost;
  ++r_.steps;
}

EpisodeResult EpisodeAccumulator::result() const {
  EpisodeResult r = r_;
  r.instant_coverage_mean = r.steps ? instant_sum_ / r.steps : 0;
  r.efficiency = r.transmitted ? static_cast<double>(r.decoded) / r.transmitted : 1.0;
  return r;
}

MeanStd mean_std(const std::vector<double>& values) {
  MeanStd s;
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= values.size();
  for (double v : values) s.std += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(s.std / values.size());
  return s;
}

double standard_error(const MeanStd& spread, size_t count) {
  return count > 1 ? spread.std / std::sqrt(static_cast<double>(count - 1)) : 0.0;
}

nlohmann::json summarize_episodes(const std::string& policy, const std::vector<EpisodeResult>& episodes) {
  std::vector<double> coverage, reward, efficiency, instant, db_sum;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& e : episodes) {
    coverage.push_back(e.coverage);
    reward.push_back(e.discounted_reward);
    efficiency.push_back(e.efficiency);
    instant.push_back(e.instant_coverage_mean);
    db_sum.push_back(e.total_reward_db_sum);
    rows.push_back({{"coverage", e.coverage},
                    {"instant_coverage_mean", e.instant_coverage_mean},
                    {"discounted_reward", e.discounted_reward},
                    {"reward_db_sum", e.total_reward_db_sum},
                    {"efficiency", e.efficiency},
                    {"transmitted", e.transmitted},
                    {"decoded", e.decoded},
                    {"detected", e.detected},
                    {"lost", e.lost},
                    {"steps", e.steps}});
  }
  const auto c = mean_std(coverage), r = mean_std(reward), f = mean_std(efficiency), i = mean_std(instant);
  const size_t n = episodes.size();
  return {{"policy", policy},
          {"episodes", n},
          {"coverage_mean", c.mean},
          {"coverage_std", c.std},
          {"coverage_stderr", standard_error(c, n)},
          {"discounted_reward_mean", r.mean},
          {"discounted_reward_std", r.std},
          {"efficiency_mean", f.mean},
          {"efficiency_std", f.std},
          {"instant_coverage_mean", i.mean},
          {"instant_coverage_std", i.std},
          {"instant_coverage_stderr", standard_error(i, n)},
          {"reward_db_sum_mean", mean_std(db_sum).mean},
          {"per_episode", rows}};
}

}  // namespace isac::sim
