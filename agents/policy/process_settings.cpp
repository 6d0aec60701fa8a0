#include "agents/policy/process_settings.hpp"

#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include <ATen/Parallel.h>

#include "agents/policy/gemm.hpp"

namespace isac::policy {

void set_torch_threads(int threads) { at::set_num_threads(threads); }

bool prefer_avx512_kernels() {
  if (const char* chosen = std::getenv("ATEN_CPU_CAPABILITY")) return std::strcmp(chosen, "avx512") == 0;
  // Torch trusts the variable without checking the CPU: set it only where the kernels can run.
  if (!__builtin_cpu_supports("avx512f") || !__builtin_cpu_supports("avx512bw") ||
      !__builtin_cpu_supports("avx512dq") || !__builtin_cpu_supports("avx512vl")) {
    return false;
  }
  return setenv("ATEN_CPU_CAPABILITY", "avx512", 0) == 0;
}

void keep_freed_memory() {
  // Rollout and update tensors (up to ~50 MB each at 64 environments) are freed and
  // reallocated every update; glibc would otherwise map them fresh each time and the page
  // faults would cost more than the arithmetic (measured: 15,000 vs 7,000 env-steps/s).
  static const bool done = [] {
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }();
  (void)done;
}

void apply_training_settings(int torch_threads, int gemm_threads) {
  set_torch_threads(torch_threads);
  set_gemm_threads(gemm_threads);
  keep_freed_memory();
}

}  // namespace isac::policy
