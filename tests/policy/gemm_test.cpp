// The matrix products split over threads: close to the serial result, bit-identical for a
// given thread count, and correct when two threads issue large products at once.
#include "agents/policy/gemm.hpp"

#include <cmath>
#include <functional>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace isac::policy {
namespace {

std::vector<float> random_matrix(size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(count);
  for (auto& x : v) x = u(rng);
  return v;
}

// The four products of a 4096 x 96 x 24 problem (9.4 M multiply-adds: above the split size),
// concatenated.
std::vector<float> all_products() {
  const int m = 4096, n = 96, k = 24;
  const auto a = random_matrix(static_cast<size_t>(m) * k, 1), b = random_matrix(static_cast<size_t>(n) * k, 2),
             bias = random_matrix(n, 3), kn = random_matrix(static_cast<size_t>(k) * n, 4),
             big_kn = random_matrix(static_cast<size_t>(m) * n, 6);
  std::vector<float> abt(static_cast<size_t>(m) * n), abt_add(abt.size(), 0.5f), ab(abt.size()),
      atb(static_cast<size_t>(k) * n);
  gemm_abt(a.data(), b.data(), bias.data(), abt.data(), m, n, k);
  gemm_abt_add(a.data(), b.data(), abt_add.data(), m, n, k);
  gemm_ab(a.data(), kn.data(), ab.data(), m, n, k);
  // C[k, n] = A[m, k]^T B[m, n]: the weight-gradient shape, reduced over the 4096 rows.
  gemm_atb(a.data(), big_kn.data(), atb.data(), k, n, m);
  std::vector<float> out;
  for (const auto* v : {&abt, &abt_add, &ab, &atb}) out.insert(out.end(), v->begin(), v->end());
  return out;
}

TEST(Gemm, SplitProductsMatchTheSerialOnesAndRepeatExactly) {
  set_gemm_threads(1);
  const auto serial = all_products();
  for (int threads : {2, 3}) {
    set_gemm_threads(threads);
    ASSERT_EQ(gemm_threads(), threads);
    const auto split = all_products(), again = all_products();
    EXPECT_EQ(split, again) << threads << " threads";
    ASSERT_EQ(split.size(), serial.size());
    for (size_t i = 0; i < split.size(); ++i) {
      ASSERT_NEAR(split[i], serial[i], 1e-4f * (1.0f + std::fabs(serial[i]))) << "element " << i << ", " << threads;
    }
  }
  set_gemm_threads(1);
}

TEST(Gemm, ConcurrentLargeProductsAreCorrect) {
  // Rollout threads may issue products while another holds the pool: those run serially.
  set_gemm_threads(1);
  const auto expected = all_products();
  set_gemm_threads(2);
  std::vector<std::vector<float>> results(3);
  std::vector<std::thread> callers;
  for (auto& r : results)
    callers.emplace_back([&r] {
      for (int i = 0; i < 3; ++i) r = all_products();
    });
  for (auto& c : callers) c.join();
  for (const auto& r : results) {
    ASSERT_EQ(r.size(), expected.size());
    for (size_t i = 0; i < r.size(); ++i) ASSERT_NEAR(r[i], expected[i], 1e-4f * (1.0f + std::fabs(expected[i])));
  }
  set_gemm_threads(1);
}

}  // namespace
}  // namespace isac::policy
