// Returns and GAE on hand-worked examples: 3 steps, 2 rows, gamma 0.5.
#include "services/train/returns.hpp"

#include <vector>

#include <gtest/gtest.h>

namespace isac::train {
namespace {

// Rewards [step][row]: row 0 gets 1, 2, 4; row 1 gets 0, 0, 8.
const std::vector<float> kRewards{1, 0, 2, 0, 4, 8};

TEST(Returns, DiscountedReturnsRunBackwardsFromZero) {
  std::vector<float> g(6);
  discounted_returns(kRewards.data(), 3, 2, 0.5, 1.0, g.data());
  // Row 0: G_2 = 4, G_1 = 2 + 2 = 4, G_0 = 1 + 2 = 3. Row 1: 8, 4, 2.
  EXPECT_EQ(g, (std::vector<float>{3, 2, 4, 4, 4, 8}));
  // Scaled, in place.
  std::vector<float> in_place = kRewards;
  discounted_returns(in_place.data(), 3, 2, 0.5, 0.25, in_place.data());
  EXPECT_EQ(in_place, (std::vector<float>{0.75f, 0.5f, 1, 1, 1, 2}));
}

TEST(Returns, GaeWithLambdaOneIsTheReturnMinusTheValue) {
  const std::vector<float> values{1, 1, 2, 2, 1, 4};
  std::vector<float> a(6);
  gae_advantages(kRewards.data(), values.data(), 3, 2, 0.5, 1.0, a.data());
  EXPECT_EQ(a, (std::vector<float>{3 - 1, 2 - 1, 4 - 2, 4 - 2, 4 - 1, 8 - 4}));
  // lambda 0: the one-step TD errors r_t + gamma V_{t+1} - V_t (V_3 = 0).
  gae_advantages(kRewards.data(), values.data(), 3, 2, 0.5, 0.0, a.data());
  EXPECT_EQ(a, (std::vector<float>{1 + 1 - 1, 0 + 1 - 1, 2 + 0.5f - 2, 0 + 2 - 2, 4 - 1, 8 - 4}));
  // lambda 0.5 on row 0: delta = 1, 0.5, 3; A_2 = 3, A_1 = 0.5 + 0.25 * 3 = 1.25,
  // A_0 = 1 + 0.25 * 1.25 = 1.3125.
  gae_advantages(kRewards.data(), values.data(), 3, 2, 0.5, 0.5, a.data());
  EXPECT_EQ(a[0], 1.3125f);
  EXPECT_EQ(a[2], 1.25f);
  EXPECT_EQ(a[4], 3.0f);
}

}  // namespace
}  // namespace isac::train
