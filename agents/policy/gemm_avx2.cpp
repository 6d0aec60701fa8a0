// The AVX2 + FMA build of the gemm kernels (compiled with -mavx2 -mfma; called only when
// the CPU has both). Eigen is renamed here so its inline code never meets the baseline's.
#define Eigen isac_eigen_avx2
#define GEMM_NS avx2
#include "agents/policy/gemm_kernels.inc"
