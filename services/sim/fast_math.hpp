// Batched exp and log10 with exactly the bits of std::exp and std::log10, for the world
// model's link budgets (the RCS and received powers in dB to linear, the SNRs and path losses
// back to dB). Where the CPU has AVX-512 and the C library's exp and log10 are glibc 2.36's
// (checked once, on first use, against a fixed set of inputs), eight values are done at a time
// by the same operations in the same order; a value off their fast paths (zero, subnormal,
// negative, huge, infinite, NaN, or log10 of a mantissa near 1) goes to the std:: function.
// Elsewhere both are plain loops over the std:: functions. Either way the results are the
// std:: functions' bits, so episodes do not depend on which code ran.
#pragma once

namespace isac::sim {

// ln 10 / 10: a power in dB times this is the exponent of its linear value (exp_batch's input).
inline constexpr double kLn10Over10 = 0.23025850929940458;

// y[i] = std::exp(x[i]) for i < n; y may be x.
void exp_batch(const double* x, double* y, int n);

// y[i] = std::log10(x[i]) for i < n; y may be x.
void log10_batch(const double* x, double* y, int n);

// Whether exp_batch and log10_batch run their AVX-512 code here.
bool fast_math_uses_avx512();

namespace avx512 {
// The AVX-512 kernels (fast_math_avx512.cpp); call only where fast_math_uses_avx512().
void exp_batch(const double* x, double* y, int n);
void log10_batch(const double* x, double* y, int n);
}  // namespace avx512

}  // namespace isac::sim
