#include "policy/gemm.hpp"

#define GEMM_NS baseline
#include "policy/gemm_kernels.inc"

namespace isac::policy {

namespace avx2 {
void abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k);
void abt_add(const float* a, const float* b, float* c, int m, int n, int k);
void ab(const float* a, const float* b, float* c, int m, int n, int k);
void atb(const float* a, const float* b, float* c, int m, int n, int k);
}  // namespace avx2

namespace {
const bool kAvx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}  // namespace

bool gemm_uses_avx2() { return kAvx2; }

void gemm_abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k) {
  kAvx2 ? avx2::abt(a, b, bias, c, m, n, k) : baseline::abt(a, b, bias, c, m, n, k);
}

void gemm_abt_add(const float* a, const float* b, float* c, int m, int n, int k) {
  kAvx2 ? avx2::abt_add(a, b, c, m, n, k) : baseline::abt_add(a, b, c, m, n, k);
}

void gemm_ab(const float* a, const float* b, float* c, int m, int n, int k) {
  kAvx2 ? avx2::ab(a, b, c, m, n, k) : baseline::ab(a, b, c, m, n, k);
}

void gemm_atb(const float* a, const float* b, float* c, int m, int n, int k) {
  kAvx2 ? avx2::atb(a, b, c, m, n, k) : baseline::atb(a, b, c, m, n, k);
}

}  // namespace isac::policy
