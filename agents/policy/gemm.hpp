// Gemm: float matrix products for the policy network (Eigen, no Torch); large ones are split
// by rows over set_gemm_threads() threads (deterministic for a given thread count).
// LibTorch 1.13 on Debian runs its float GEMMs on the reference (netlib) BLAS, about 3
// GFLOP/s here; these run at 25 (SSE2) to 90 (AVX2 + FMA, chosen at run time) GFLOP/s.
// All matrices are dense and row-major; results are deterministic on a given machine.
#pragma once

namespace isac::policy {

// C[m, n] = A[m, k] * B[n, k]^T (+ bias[n] when bias is not null).
void gemm_abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k);
// C[m, n] += A[m, k] * B[n, k]^T.
void gemm_abt_add(const float* a, const float* b, float* c, int m, int n, int k);
// C[m, n] = A[m, k] * B[k, n].
void gemm_ab(const float* a, const float* b, float* c, int m, int n, int k);
// C[m, n] = A[k, m]^T * B[k, n].
void gemm_atb(const float* a, const float* b, float* c, int m, int n, int k);
// Whether the AVX2 + FMA kernels are in use.
bool gemm_uses_avx2();
// Threads for products of at least 2^22 multiply-adds (process-wide; 1 = serial, the default).
// Their rows are split into that many blocks, one per thread; a product issued while another
// thread's product holds the threads runs serially.
void set_gemm_threads(int threads);
// The current number.
int gemm_threads();

}  // namespace isac::policy
