#include "services/sim/rng.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/normal_fill.hpp"

namespace isac::sim {
namespace {

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    differs = differs || x != c.next_u64();
  }
  EXPECT_TRUE(differs);
}

TEST(Rng, NormalHasUnitMoments) {
  Rng r(7);
  const int n = 400000;
  double sum = 0, sq = 0, tail = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sq += x * x;
    tail += std::abs(x) > 3.442619855899 ? 1 : 0;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
  // P(|x| > R) for the ziggurat base R = 3.4426 is 5.76e-4.
  EXPECT_NEAR(tail / n, 5.76e-4, 1.5e-4);
}

TEST(Rng, UniformInRange) {
  Rng r(1);
  for (int i = 0; i < 10000; ++i) {
    const double u = r.uniform(2, 5);
    EXPECT_GE(u, 2);
    EXPECT_LT(u, 5);
    EXPECT_LT(r.below(7), 7u);
  }
}

TEST(Rng, DerivedSeedsDifferPerStream) {
  EXPECT_NE(derive_seed(1, 0), derive_seed(1, 1));
  EXPECT_NE(derive_seed(1, 0, 1), derive_seed(1, 0, 2));
  EXPECT_EQ(derive_seed(5, 3, 2, 1), derive_seed(5, 3, 2, 1));
}

TEST(Rng, StateRoundTrip) {
  Rng a(9);
  a.next_u64();
  const auto st = a.state();
  const double x = a.normal();
  Rng b;
  b.set_state(st);
  EXPECT_EQ(x, b.normal());
}

TEST(Rng, FillNormalGivesTheDrawsOfNormal) {
  // In message-sized chunks, as the world draws them: the same floats and the same state
  // afterwards, through fast path, wedges and tail (|x| beyond the base layer's edge 3.4426).
  Rng bulk(77), single(77);
  std::vector<float> chunk(24);
  int tail_draws = 0;
  for (int c = 0; c < 20000; ++c) {
    fill_normal(bulk, chunk.data(), static_cast<int>(chunk.size()));
    for (float v : chunk) {
      ASSERT_EQ(v, static_cast<float>(single.normal())) << "chunk " << c;
      tail_draws += std::abs(v) > 3.4426f;
    }
  }
  EXPECT_EQ(bulk.state(), single.state());
  EXPECT_GT(tail_draws, 50);
}

TEST(Rng, FillNormalOfDoublesGivesTheDrawsOfNormal) {
  // Chunk lengths as the world draws them (q RCS draws, M - 1 shadowing draws), bit for bit.
  Rng bulk(78), single(78);
  std::vector<double> chunk(100);
  int tail_draws = 0;
  for (int c = 0; c < 8000; ++c) {
    const int n = 1 + c % 100;
    fill_normal(bulk, chunk.data(), n);
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(chunk[i], single.normal()) << "chunk " << c << " draw " << i;
      tail_draws += std::abs(chunk[i]) > 3.4426;
    }
    ASSERT_EQ(bulk.state(), single.state()) << "chunk " << c;
  }
  EXPECT_GT(tail_draws, 50);
}

TEST(Rng, WedgeTestWithoutExpsDecidesAsWithThem) {
  // Every layer, x anywhere in its wedge (|x| from x_{l+1} to x_l, both signs), w uniform;
  // and the draws closest to the decision (w at the boundary, where the margin sends the test
  // to the exps).
  const ZigguratTables& z = ziggurat_tables();
  Rng rng(31);
  long accepted = 0, compared = 0;
  for (int trial = 0; trial < 4000000; ++trial) {
    const int layer = 1 + static_cast<int>(rng.below(127));
    const double u = rng.uniform(z.ratio[layer], 1.0) * (rng.below(2) ? -1.0 : 1.0);
    const double x = u * z.x[layer];
    const double f0 = std::exp(-0.5 * (z.x[layer] * z.x[layer] - x * x));
    const double f1 = std::exp(-0.5 * (z.x[layer + 1] * z.x[layer + 1] - x * x));
    double w = rng.uniform();
    if (trial % 4 == 0) {
      // The w where f1 + w (f0 - f1) = 1, nudged by a few ulps either way.
      w = (f1 - 1) / (f1 - f0);
      const int nudge = static_cast<int>(rng.below(9)) - 4;
      for (int k = 0; k < std::abs(nudge); ++k) w = std::nextafter(w, nudge > 0 ? 1.0 : 0.0);
      if (!(w >= 0 && w < 1)) continue;
    }
    const bool exact = f1 + w * (f0 - f1) < 1.0;
    ASSERT_EQ(Rng::wedge_accepts(z, layer, x, w), exact) << "layer " << layer << " x " << x << " w " << w;
    accepted += exact;
    ++compared;
  }
  EXPECT_GT(compared, 3500000);
  EXPECT_GT(accepted, compared / 10);
  EXPECT_LT(accepted, compared * 9 / 10);
}

}  // namespace
}  // namespace isac::sim
