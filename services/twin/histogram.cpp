#include "services/twin/histogram.hpp"

#include <algorithm>
#include <cmath>

namespace isac::twin {

namespace {

// Log-spaced buckets between kLowest_ms and kHighest_ms.
const int kDecades =
    static_cast<int>(std::lround(std::log10(DurationHistogram::kHighest_ms / DurationHistogram::kLowest_ms)));
const int kLogBuckets = kDecades * DurationHistogram::kBucketsPerDecade;
// Bucket 0: below kLowest_ms; 1..kLogBuckets: log-spaced; kLogBuckets + 1: kHighest_ms and above.
const int kBuckets = kLogBuckets + 2;

}  // namespace

DurationHistogram::DurationHistogram() : buckets_(kBuckets, 0) {}

int DurationHistogram::bucket_of(double value_ms) {
  if (!(value_ms >= kLowest_ms)) return 0;
  if (value_ms >= kHighest_ms) return kLogBuckets + 1;
  const int i = static_cast<int>(std::floor(std::log10(value_ms / kLowest_ms) * kBucketsPerDecade));
  return 1 + std::clamp(i, 0, kLogBuckets - 1);
}

double DurationHistogram::middle_ms(int bucket) {
  if (bucket == 0) return kLowest_ms;
  if (bucket == kLogBuckets + 1) return kHighest_ms;
  return kLowest_ms * std::pow(10.0, (bucket - 0.5) / kBucketsPerDecade);
}

void DurationHistogram::add(double value_ms) {
  ++buckets_[bucket_of(value_ms)];
  ++count_;
  sum_ms_ += value_ms;
}

double DurationHistogram::quantile_ms(double q) const {
  if (count_ == 0) return 0;
  const uint64_t rank = std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_))));
  uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += buckets_[b];
    if (seen >= rank) return middle_ms(b);
  }
  return middle_ms(kBuckets - 1);
}

uint64_t DurationHistogram::count_below(double bound_ms) const {
  uint64_t below = 0;
  for (int b = 0; b < bucket_of(bound_ms); ++b) below += buckets_[b];
  return below;
}

DurationHistogram DurationHistogram::since(const DurationHistogram& earlier) const {
  DurationHistogram d;
  for (int b = 0; b < kBuckets; ++b) d.buckets_[b] = buckets_[b] - earlier.buckets_[b];
  d.count_ = count_ - earlier.count_;
  d.sum_ms_ = sum_ms_ - earlier.sum_ms_;
  return d;
}

}  // namespace isac::twin
