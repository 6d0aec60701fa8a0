// Episode statistics: accumulates the per-step metrics of one episode (discounted reward,
// coverage, communication efficiency) and summarises many episodes as the JSON object that
// `isac eval --json` and `isac-twin --episodes` print.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/sim/world.hpp"

namespace isac::sim {

// Results of one finished episode.
struct EpisodeResult {
  // Share of targets sensed at least once during the episode, in [0, 1].
  double coverage = 0;
  // Mean over steps of the share of targets sensed at that step.
  double instant_coverage_mean = 0;
  // sum_t discount^(t-1) R^t under the configured reward mode.
  double discounted_reward = 0;
  // Undiscounted sum of the configured reward, and of Eq. 1 literally (dB sum).
  double total_reward = 0, total_reward_db_sum = 0;
  // Decoded / transmitted messages over the episode, in [0, 1] (1 when nothing was sent).
  double efficiency = 1;
  // Message counts over the episode.
  long transmitted = 0, decoded = 0, detected = 0, lost = 0;
  // Steps taken.
  int steps = 0;
};

// Adds up one episode's step metrics.
class EpisodeAccumulator {
 public:
  explicit EpisodeAccumulator(double discount) : discount_(discount) {}
  // Adds the metrics of the next step.
  void add(const StepMetrics& m);
  // The episode so far.
  EpisodeResult result() const;

 private:
  double discount_;
  double weight_ = 1;
  double instant_sum_ = 0;
  EpisodeResult r_;
};

// Mean and (population) standard deviation.
struct MeanStd {
  double mean = 0, std = 0;
};
MeanStd mean_std(const std::vector<double>& values);

// Standard error of the mean of `count` values whose population spread is `spread`:
// the sample standard deviation over sqrt(count), i.e. std / sqrt(count - 1); 0 below 2 values.
double standard_error(const MeanStd& spread, size_t count);

// The summary object: policy, episodes, coverage_mean/std/stderr, discounted_reward_mean/std,
// efficiency_mean/std, instant_coverage_mean/std/stderr, reward_db_sum_mean, and per-episode
// rows. coverage is the share of targets sensed at least once in the episode;
// instant_coverage the share sensed in each step, averaged over the episode's steps.
nlohmann::json summarize_episodes(const std::string& policy, const std::vector<EpisodeResult>& episodes);

}  // namespace isac::sim
