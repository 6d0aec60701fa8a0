// Histogram: a fixed-size record of durations for a service that runs until stopped. Log-
// spaced buckets (kBucketsPerDecade per decade from kLowest_ms to kHighest_ms, plus one
// below and one above) keep its memory constant however many values it takes; quantiles
// are estimated at a bucket's geometric middle, so within half a bucket (about 1.2 %) of the
// exact nearest-rank value. Count, sum and mean are exact. Not thread-safe.
#pragma once

#include <cstdint>
#include <vector>

namespace isac::twin {

// Durations (ms) in fixed log-spaced buckets.
class DurationHistogram {
 public:
  // Buckets per factor of ten.
  static constexpr int kBucketsPerDecade = 100;
  // Range of the log-spaced buckets (ms); values outside fall in the two end buckets.
  static constexpr double kLowest_ms = 1e-4, kHighest_ms = 1e5;

  // An empty histogram.
  DurationHistogram();
  // Records one duration (ms).
  void add(double value_ms);
  // Values recorded.
  uint64_t count() const { return count_; }
  // Their sum (ms) and mean (ms; 0 when empty).
  double sum_ms() const { return sum_ms_; }
  double mean_ms() const { return count_ == 0 ? 0 : sum_ms_ / static_cast<double>(count_); }
  // The q-quantile (nearest rank) estimated at its bucket's middle (ms; 0 when empty).
  double quantile_ms(double q) const;
  // Values recorded below `bound_ms`, to within its bucket (values in the bound's own bucket
  // are not counted): a Prometheus bucket count.
  uint64_t count_below(double bound_ms) const;
  // What was recorded since `earlier`, a copy of this histogram taken before.
  DurationHistogram since(const DurationHistogram& earlier) const;

 private:
  // Bucket of a value, and the value a bucket stands for.
  static int bucket_of(double value_ms);
  static double middle_ms(int bucket);

  std::vector<uint64_t> buckets_;
  uint64_t count_ = 0;
  double sum_ms_ = 0;
};

}  // namespace isac::twin
