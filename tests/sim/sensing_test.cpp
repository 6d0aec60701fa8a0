#include "services/sim/sensing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/rng.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

TEST(Sensing, ConstantAt28GHz) { EXPECT_NEAR(sensing_constant_db(28e9), -72.383, 5e-4); }

TEST(Sensing, HandComputedLinkBudget) {
  // 46 + 11 + 11 + 99 - 72.383 - 12.8 - 20 log10(300 * 100) = -7.733 dB.
  const Config c = testing::paper_config();
  const double budget = sensing_budget_db(c.sensing, c.uav.gain_dbi);
  EXPECT_NEAR(budget, 46 + 11 + 11 + 99 - 72.3834, 1e-3);
  const Vec3 bs{0, 0, 25}, target{300, 0, 25}, uav{400, 0, 25};
  const double snr = sensing_snr_db(budget, -12.8, distance_m(bs, target), distance_m(target, uav));
  EXPECT_NEAR(snr, -7.73, 0.01);
  const double by_hand = 46 + 11 + 11 + 99 + sensing_constant_db(28e9) - 12.8 - 20 * std::log10(30000.0);
  EXPECT_NEAR(snr, by_hand, 1e-9);
}

TEST(Sensing, SecondHandComputedBudget) {
  // 3-D distances: BS (0,0,30), target (30,40,30) -> 50 m; UAV (30,40,90) -> 60 m above.
  // 94.6166 - 5 - 20 log10(3000) = 94.6166 - 5 - 69.5424 = 20.074 dB.
  const Config c = testing::paper_config();
  const double budget = sensing_budget_db(c.sensing, c.uav.gain_dbi);
  const Vec3 bs{0, 0, 30}, target{30, 40, 30}, uav{30, 40, 90};
  EXPECT_NEAR(sensing_snr_db(budget, -5, distance_m(bs, target), distance_m(target, uav)), 20.074, 1e-3);
}

TEST(Sensing, SnrFallsWithDistance) {
  const Config c = testing::paper_config();
  const double budget = sensing_budget_db(c.sensing, c.uav.gain_dbi);
  double previous = 1e300;
  for (double d = 1; d < 5000; d *= 1.3) {
    const double snr = sensing_snr_db(budget, -12.81, 200, d);
    EXPECT_LT(snr, previous);
    previous = snr;
  }
  // Doubling one leg costs 6.02 dB.
  EXPECT_NEAR(sensing_snr_db(budget, 0, 100, 50) - sensing_snr_db(budget, 0, 100, 100), 6.0206, 1e-4);
}

TEST(Sensing, RankRuleKeepsBestQmaxAboveThreshold) {
  // 2 BSs x 3 targets, link index = bs * 3 + target.
  const std::vector<double> snr{5, -20, 12, 7, 3, -11};
  int out[6];
  const int n = select_sensed_links(snr.data(), 6, -10, 3, out);
  ASSERT_EQ(n, 3);
  EXPECT_EQ(out[0], 2);  // 12
  EXPECT_EQ(out[1], 3);  // 7
  EXPECT_EQ(out[2], 0);  // 5
  // Below threshold is never sensed even with room to spare.
  const int all = select_sensed_links(snr.data(), 6, -10, 6, out);
  EXPECT_EQ(all, 4);
}

TEST(Sensing, RankTiesBrokenByLowerBsThenLowerTarget) {
  // Equal SNR everywhere: ranks follow (bs, target) order.
  const std::vector<double> snr(8, 1.0);  // K = 2, q = 4
  int out[8];
  ASSERT_EQ(select_sensed_links(snr.data(), 8, 0, 3, out), 3);
  EXPECT_EQ(out[0], 0);
  EXPECT_EQ(out[1], 1);
  EXPECT_EQ(out[2], 2);
  // A tie at the cut: BS 0 target 3 (index 3) beats BS 1 target 0 (index 4).
  const std::vector<double> snr2{9, 0, 0, 5, 5, 0, 0, 0};
  ASSERT_EQ(select_sensed_links(snr2.data(), 8, -1, 2, out), 2);
  EXPECT_EQ(out[0], 0);
  EXPECT_EQ(out[1], 3);
}

TEST(Sensing, ThresholdIsInclusive) {
  const std::vector<double> snr{-10.0, -10.000001};
  int out[2];
  ASSERT_EQ(select_sensed_links(snr.data(), 2, -10.0, 2, out), 1);
  EXPECT_EQ(out[0], 0);
}

TEST(Sensing, SelectionMatchesFullSortOnRandomData) {
  Rng rng(3);
  std::vector<double> snr(400);
  int out[10];
  for (int trial = 0; trial < 200; ++trial) {
    for (auto& v : snr) v = std::round(rng.uniform(-30, 30));  // many ties
    std::vector<int> ref;
    for (int l = 0; l < 400; ++l)
      if (snr[l] >= 0) ref.push_back(l);
    std::stable_sort(ref.begin(), ref.end(), [&](int a, int b) { return snr[a] > snr[b]; });
    ref.resize(std::min<size_t>(ref.size(), 10));
    const int n = select_sensed_links(snr.data(), 400, 0, 10, out);
    ASSERT_EQ(n, static_cast<int>(ref.size()));
    for (int r = 0; r < n; ++r) EXPECT_EQ(out[r], ref[r]) << "trial " << trial << " rank " << r;
  }
}

TEST(Sensing, FactoredSelectionMatchesTheFullRule) {
  // K = 4 BSs x q = 60 targets, values on a coarse grid so that ties are common.
  Rng rng(11);
  const int K = 4, q = 60, q_max = 7;
  std::vector<double> bs_target(K * q), best(q), leg(q), full(K * q), snr_out(q_max);
  int a[q_max], b[q_max];
  for (int trial = 0; trial < 300; ++trial) {
    for (auto& v : bs_target) v = std::pow(2.0, static_cast<int>(rng.below(6)));
    for (auto& v : leg) v = std::pow(2.0, -static_cast<int>(rng.below(6)));
    for (int i = 0; i < q; ++i) {
      best[i] = 0;
      for (int k = 0; k < K; ++k) best[i] = std::max(best[i], bs_target[k * q + i]);
    }
    for (int k = 0; k < K; ++k)
      for (int i = 0; i < q; ++i) full[k * q + i] = bs_target[k * q + i] * leg[i];
    const double threshold = trial % 2 ? 1.0 : 0.25;
    const int n_full = select_sensed_links(full.data(), K * q, threshold, q_max, a);
    const int n_fact = select_sensed_links_factored(bs_target.data(), best.data(), leg.data(), K, q, threshold, q_max,
                                                    b, snr_out.data());
    ASSERT_EQ(n_full, n_fact) << trial;
    for (int r = 0; r < n_full; ++r) {
      EXPECT_EQ(a[r], b[r]) << "trial " << trial << " rank " << r;
      EXPECT_EQ(full[a[r]], snr_out[r]);
    }
  }
}

// The resolution limit by its definition: every link at or above the threshold, sorted by
// (SNR descending, index ascending), the first q_max.
std::vector<int> brute_force_selection(const std::vector<double>& snr, double threshold, int q_max) {
  std::vector<int> links;
  for (int l = 0; l < static_cast<int>(snr.size()); ++l) {
    if (snr[l] >= threshold) links.push_back(l);
  }
  std::sort(links.begin(), links.end(), [&](int a, int b) { return snr[a] > snr[b] || (snr[a] == snr[b] && a < b); });
  if (static_cast<int>(links.size()) > q_max) links.resize(q_max);
  return links;
}

TEST(Sensing, RankedSelectionEqualsTheBruteForceRule) {
  // Scenes of every shape the ranked selection has a path for: few and many links above the
  // threshold (up to all of them, through the candidate buffer's refills), values on a coarse
  // grid (ties everywhere, so the index decides) or continuous, q_max from 1 to past the
  // ranked limit (the fallback), 1 to 8 base stations.
  Rng rng(12);
  const int qs[] = {1, 3, 10, 60, 100, 257, 1000};
  const int ks[] = {1, 2, 4, 8};
  const int q_maxes[] = {1, 2, 7, 10, 25, 60, 88, 92, 93, 200};
  long compared = 0, ties = 0, full = 0;
  for (int trial = 0; trial < 6000; ++trial) {
    const int q = qs[rng.below(7)], K = ks[rng.below(4)], q_max = q_maxes[rng.below(10)];
    const int grid = static_cast<int>(rng.below(3));  // 0: continuous, 1: coarse grid, 2: all equal
    std::vector<double> bs_target(static_cast<size_t>(K) * q), best(q), leg(q), full_snr(bs_target.size());
    for (auto& v : bs_target) {
      v = grid == 0 ? std::exp(rng.uniform(-3, 3)) : grid == 1 ? std::pow(2.0, static_cast<int>(rng.below(4))) : 2.0;
    }
    for (auto& v : leg) {
      v = grid == 0 ? std::exp(rng.uniform(-3, 3)) : grid == 1 ? std::pow(2.0, -static_cast<int>(rng.below(3))) : 0.5;
    }
    for (int i = 0; i < q; ++i) {
      best[i] = 0;
      for (int k = 0; k < K; ++k) best[i] = std::max(best[i], bs_target[k * q + i]);
    }
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < q; ++i) full_snr[k * q + i] = bs_target[k * q + i] * leg[i];
    }
    // From nothing above the threshold to everything above it; a third of the time exactly
    // one link's value (the threshold is inclusive).
    const double threshold =
        trial % 3 == 0 ? full_snr[rng.below(static_cast<uint32_t>(full_snr.size()))] : std::exp(rng.uniform(-7, 7));
    const std::vector<int> want = brute_force_selection(full_snr, threshold, q_max);
    std::vector<double> by_target(bs_target.size());
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < q; ++i) by_target[i * K + k] = bs_target[k * q + i];
    }
    for (const bool portable : {false, true}) {
      std::vector<int> got(q_max, -2);
      std::vector<double> got_snr(q_max, -2);
      const int n = portable ? select_sensed_links_ranked_portable(by_target.data(), best.data(), leg.data(), K, q,
                                                                   threshold, q_max, got.data(), got_snr.data())
                             : select_sensed_links_ranked(by_target.data(), best.data(), leg.data(), K, q, threshold,
                                                          q_max, got.data(), got_snr.data());
      ASSERT_EQ(n, static_cast<int>(want.size())) << "trial " << trial << " portable " << portable;
      for (int r = 0; r < n; ++r) {
        ASSERT_EQ(got[r], want[r]) << "trial " << trial << " portable " << portable << " rank " << r << " q " << q
                                   << " K " << K << " q_max " << q_max;
        ASSERT_EQ(got_snr[r], full_snr[want[r]]) << "trial " << trial << " rank " << r;
        ties += r > 0 && got_snr[r] == got_snr[r - 1];
        ++compared;
      }
      full += n == q_max;
    }
  }
  EXPECT_GT(compared, 100000);
  EXPECT_GT(ties, 10000);
  EXPECT_GT(full, 2000);
  std::printf("ranked selection: AVX-512 %s\n", sensing_uses_avx512() ? "used" : "not available");
}

TEST(Sensing, UavLinksFromPositionsEqualTheBruteForceRule) {
  // One UAV among targets scattered around it (some inside the distance floor), the threshold a
  // third of the time exactly one link's value: the links whose product lands on the threshold
  // are the ones a division-free pre-test could lose.
  Rng rng(21);
  const int qs[] = {30, 100, 257, 1000};
  const int ks[] = {1, 4, 8};
  const int q_maxes[] = {1, 3, 10, 40};
  long compared = 0, at_threshold = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int q = qs[rng.below(4)], K = ks[rng.below(3)], q_max = q_maxes[rng.below(4)];
    const double min_d2 = 25.0;
    std::vector<double> x(q), y(q), z(q), by_target(static_cast<size_t>(K) * q), best(q), leg(q), scratch(q);
    const double uav[3] = {rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(50, 150)};
    for (int i = 0; i < q; ++i) {
      const bool close = rng.below(20) == 0;
      x[i] = uav[0] + (close ? rng.uniform(-2, 2) : rng.uniform(-800, 800));
      y[i] = uav[1] + (close ? rng.uniform(-2, 2) : rng.uniform(-800, 800));
      z[i] = close ? uav[2] + rng.uniform(-2, 2) : rng.uniform(0, 120);
      const double dx = uav[0] - x[i], dy = uav[1] - y[i], dz = uav[2] - z[i];
      leg[i] = 1.0 / std::max(dx * dx + dy * dy + dz * dz, min_d2);
      best[i] = 0;
      for (int k = 0; k < K; ++k) {
        by_target[i * K + k] = std::exp(rng.uniform(5, 14));
        best[i] = std::max(best[i], by_target[i * K + k]);
      }
    }
    std::vector<double> full_snr(static_cast<size_t>(K) * q);
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < q; ++i) full_snr[k * q + i] = by_target[i * K + k] * leg[i];
    }
    const double threshold =
        trial % 3 == 0 ? full_snr[rng.below(static_cast<uint32_t>(full_snr.size()))] : std::exp(rng.uniform(-6, 0));
    const std::vector<int> want = brute_force_selection(full_snr, threshold, q_max);
    std::vector<int> got(q_max, -2);
    std::vector<double> got_snr(q_max, -2);
    const int n = sense_uav_links(by_target.data(), best.data(), x.data(), y.data(), z.data(), uav, min_d2, K, q,
                                  threshold, q_max, scratch.data(), got.data(), got_snr.data());
    ASSERT_EQ(n, static_cast<int>(want.size())) << "trial " << trial;
    for (int r = 0; r < n; ++r) {
      ASSERT_EQ(got[r], want[r]) << "trial " << trial << " rank " << r << " q " << q << " K " << K;
      ASSERT_EQ(got_snr[r], full_snr[want[r]]) << "trial " << trial << " rank " << r;
      at_threshold += got_snr[r] == threshold;
      ++compared;
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_GT(at_threshold, 40);
}

TEST(Sensing, GainsScaledByTargetAreTheScalarProducts) {
  Rng rng(22);
  for (const int K : {1, 3, 4, 8}) {
    for (const int q : {1, 7, 8, 9, 100, 203}) {
      std::vector<double> gain(static_cast<size_t>(K) * q), rcs(q), by_target(gain.size()), best(q);
      for (auto& v : gain) v = std::exp(rng.uniform(-20, 20));
      for (auto& v : rcs) v = std::exp(rng.uniform(-5, 5));
      scale_gains_by_target(gain.data(), rcs.data(), K, q, by_target.data(), best.data());
      for (int i = 0; i < q; ++i) {
        double b = 0;
        for (int k = 0; k < K; ++k) {
          const double v = gain[k * q + i] * rcs[i];
          ASSERT_EQ(by_target[i * K + k], v) << "K " << K << " q " << q << " i " << i << " k " << k;
          b = std::max(b, v);
        }
        ASSERT_EQ(best[i], b) << "K " << K << " q " << q << " i " << i;
      }
    }
  }
}

TEST(Sensing, CoordinatesSplitByAxis) {
  for (const int n : {0, 1, 7, 8, 9, 16, 100, 203}) {
    std::vector<double> xyz(3 * static_cast<size_t>(n)), x(n, -1), y(n, -1), z(n, -1);
    for (size_t k = 0; k < xyz.size(); ++k) xyz[k] = 0.5 * static_cast<double>(k) + 1e-3;
    split_coordinates(xyz.data(), n, x.data(), y.data(), z.data());
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(x[i], xyz[3 * i]) << "n " << n << " i " << i;
      ASSERT_EQ(y[i], xyz[3 * i + 1]) << "n " << n << " i " << i;
      ASSERT_EQ(z[i], xyz[3 * i + 2]) << "n " << n << " i " << i;
    }
  }
}

TEST(Sensing, LinkSplitterEqualsDivision) {
  // Every link of scenes up to the exact method's limit (2^20 links), and past it (division).
  for (const int K : {1, 4, 8}) {
    for (const int q : {1, 2, 3, 7, 100, 999, 1000, 4097, 65535, 131071, 262145}) {
      const LinkSplitter split(K, q);
      const int64_t links = static_cast<int64_t>(K) * q;
      const int64_t step = links > 2000000 ? 7 : 1;
      for (int64_t l = 0; l < links; l += step) {
        const int li = static_cast<int>(l);
        ASSERT_EQ(split.bs(li), li / q) << "K " << K << " q " << q << " l " << l;
        ASSERT_EQ(split.target(li), li % q) << "K " << K << " q " << q << " l " << l;
      }
    }
  }
}

}  // namespace
}  // namespace isac::sim
