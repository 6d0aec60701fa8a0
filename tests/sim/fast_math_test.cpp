#include "services/sim/fast_math.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gnu/libc-version.h>
#include <gtest/gtest.h>

#include "services/sim/rng.hpp"

namespace isac::sim {
namespace {

uint64_t bits_of(double v) {
  uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

double double_of(uint64_t b) {
  double v;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

// Inputs of every kind: the ranges the world model uses, uniform in exponent over all
// doubles, raw random bits (NaNs, infinities, subnormals, negatives), and exact edges.
std::vector<double> many_inputs(int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<double> x;
  x.reserve(n + 64);
  for (int i = 0; i < n; ++i) {
    switch (i % 5) {
      case 0:
        x.push_back(rng.uniform(-60.0, 20.0));  // dB / 10 * ln 10: received powers, RCS
        break;
      case 1:
        x.push_back(std::pow(10.0, rng.uniform(-45.0, 15.0)));  // linear powers, distances
        break;
      case 2:
        x.push_back(rng.uniform(0.9, 1.1));  // log's path near 1, exp near 1
        break;
      case 3:
        x.push_back(rng.uniform(-800.0, 800.0));  // beyond exp's fast path
        break;
      default:
        x.push_back(double_of(rng.next_u64()));
    }
  }
  const double edges[] = {0.0,
                          -0.0,
                          1.0,
                          -1.0,
                          0x1p-54,
                          -0x1p-54,
                          0x1p-55,
                          512.0,
                          -512.0,
                          709.78,
                          -745.13,
                          1e-310,
                          1e308,
                          0x1p-1022,
                          0x1.fffffffffffffp+1023,
                          0.9375,
                          1.0625,
                          0.5,
                          2.0,
                          std::numeric_limits<double>::infinity(),
                          -std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::quiet_NaN()};
  for (double e : edges) x.push_back(e);
  return x;
}

// Counts the values where the batch differs in any bit from the scalar function.
template <typename Batch, typename Scalar>
int64_t mismatches(Batch batch, Scalar scalar, const std::vector<double>& x) {
  std::vector<double> y(x.size());
  batch(x.data(), y.data(), static_cast<int>(x.size()));
  int64_t bad = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (bits_of(y[i]) != bits_of(scalar(x[i]))) {
      if (bad < 5) ADD_FAILURE() << "x = " << std::hexfloat << x[i] << ": " << y[i] << " against " << scalar(x[i]);
      ++bad;
    }
  }
  return bad;
}

double std_exp(double v) { return std::exp(v); }
double std_log10(double v) { return std::log10(v); }

TEST(FastMath, BatchesGiveTheBitsOfTheStdFunctions) {
  const std::vector<double> x = many_inputs(400000, 11);
  EXPECT_EQ(mismatches(exp_batch, std_exp, x), 0);
  EXPECT_EQ(mismatches(log10_batch, std_log10, x), 0);
}

// Whether this machine can run the kernels and its C library is the one they copy.
bool glibc_236_on_avx512() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
         std::string(gnu_get_libc_version()) == "2.36";
}

TEST(FastMath, Avx512KernelsGiveTheBitsOfGlibcOnTwoMillionValues) {
  if (!glibc_236_on_avx512()) GTEST_SKIP() << "needs AVX-512 and glibc 2.36, the library the kernels copy";
  const std::vector<double> x = many_inputs(2000000, 12);
  EXPECT_EQ(mismatches(avx512::exp_batch, std_exp, x), 0);
  EXPECT_EQ(mismatches(avx512::log10_batch, std_log10, x), 0);
}

// The kernels copy glibc 2.36's code; where that library runs on an AVX-512 CPU they must be
// taken, or a broken kernel would pass unnoticed by falling back to the slow loop.
TEST(FastMath, Avx512KernelsRunWhereGlibc236HasAvx512) {
  if (!glibc_236_on_avx512()) GTEST_SKIP() << "needs AVX-512 and glibc 2.36, the library the kernels copy";
  EXPECT_TRUE(fast_math_uses_avx512());
}

TEST(FastMath, EveryLengthAndInPlace) {
  const std::vector<double> x = many_inputs(40, 13);
  for (int n = 0; n <= 40; ++n) {
    std::vector<double> e(x.begin(), x.begin() + n), l(x.begin(), x.begin() + n);
    std::vector<double> guard_e(n + 1, 7.0), guard_l(n + 1, 7.0);
    exp_batch(e.data(), e.data(), n);        // in place
    log10_batch(l.data(), l.data(), n);      // in place
    exp_batch(x.data(), guard_e.data(), n);  // the value past n is untouched
    log10_batch(x.data(), guard_l.data(), n);
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(bits_of(e[i]), bits_of(std::exp(x[i])));
      EXPECT_EQ(bits_of(l[i]), bits_of(std::log10(x[i])));
    }
    EXPECT_EQ(guard_e[n], 7.0);
    EXPECT_EQ(guard_l[n], 7.0);
  }
}

}  // namespace
}  // namespace isac::sim
