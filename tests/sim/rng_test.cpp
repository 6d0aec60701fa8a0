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

}  // namespace
}  // namespace isac::sim
