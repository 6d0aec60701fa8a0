#include "services/sim/fast_math.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace isac::sim {

namespace {

uint64_t bits_of(double v) {
  uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Inputs for the check: every table subinterval of both functions several times over, both
// sides of the fast paths' limits, and the values the world model feeds them (dB in -400 ..
// 100 scaled to exp's argument, linear powers and distances 1e-40 .. 1e12).
std::vector<double> check_inputs() {
  std::vector<double> x;
  for (int i = 0; i < 4096; ++i) x.push_back(-60.0 + 80.0 * i / 4095.0 + 1e-9 * (i % 7));
  for (int i = 0; i < 4096; ++i) x.push_back(std::pow(10.0, -40.0 + 52.0 * i / 4095.0));
  for (int i = 0; i < 512; ++i) x.push_back(0.9 + 0.2 * i / 511.0);
  const double edges[] = {0.0,   -0.0,   1.0,    0x1p-54, 0x1p-60, 511.0,    512.0,     709.0,
                          710.0, -745.0, -746.0, 1e-310,  1e308,   INFINITY, -INFINITY, NAN};
  for (double e : edges) x.push_back(e);
  return x;
}

// Whether the AVX-512 kernels give the std:: functions' bits on the check inputs.
bool kernels_agree() {
  if (!(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl"))) return false;
  const std::vector<double> x = check_inputs();
  std::vector<double> e(x.size()), l(x.size());
  avx512::exp_batch(x.data(), e.data(), static_cast<int>(x.size()));
  avx512::log10_batch(x.data(), l.data(), static_cast<int>(x.size()));
  for (size_t i = 0; i < x.size(); ++i) {
    if (bits_of(e[i]) != bits_of(std::exp(x[i])) || bits_of(l[i]) != bits_of(std::log10(x[i]))) return false;
  }
  return true;
}

bool use_avx512() {
  static const bool agree = kernels_agree();
  return agree;
}

}  // namespace

void exp_batch(const double* x, double* y, int n) {
  if (use_avx512()) return avx512::exp_batch(x, y, n);
  for (int i = 0; i < n; ++i) y[i] = std::exp(x[i]);
}

void log10_batch(const double* x, double* y, int n) {
  if (use_avx512()) return avx512::log10_batch(x, y, n);
  for (int i = 0; i < n; ++i) y[i] = std::log10(x[i]);
}

bool fast_math_uses_avx512() { return use_avx512(); }

}  // namespace isac::sim
