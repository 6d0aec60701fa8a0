// DurationHistogram (services/twin/histogram.hpp): the twin's fixed-memory timing histogram
// keeps its quantiles within its bucket resolution, also over the span since an earlier copy.
#include "services/twin/histogram.hpp"

#include <vector>

#include <gtest/gtest.h>

namespace isac::twin {
namespace {

TEST(DurationHistogramTest, QuantilesWithinBucketResolution) {
  DurationHistogram h;
  std::vector<double> values;
  for (int i = 1; i <= 1000; ++i) values.push_back(0.01 * i);  // 0.01 .. 10 ms
  for (double v : values) h.add(v);
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_NEAR(h.mean_ms(), 5.005, 1e-9);
  // Exact nearest rank: p50 = 5.00, p90 = 9.00, p99 = 9.90, max = 10.
  EXPECT_NEAR(h.quantile_ms(0.5), 5.0, 5.0 * 0.012);
  EXPECT_NEAR(h.quantile_ms(0.9), 9.0, 9.0 * 0.012);
  EXPECT_NEAR(h.quantile_ms(0.99), 9.9, 9.9 * 0.012);
  EXPECT_NEAR(h.quantile_ms(1.0), 10.0, 10.0 * 0.012);
  const DurationHistogram before = h;
  for (int i = 0; i < 10; ++i) h.add(100.0);
  const DurationHistogram tail = h.since(before);
  EXPECT_EQ(tail.count(), 10u);
  EXPECT_NEAR(tail.quantile_ms(0.5), 100.0, 1.2);
  EXPECT_EQ(DurationHistogram().quantile_ms(0.5), 0);
}

}  // namespace
}  // namespace isac::twin
