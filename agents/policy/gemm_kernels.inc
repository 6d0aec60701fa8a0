// The Eigen kernels of gemm.hpp, included by gemm.cpp (baseline ISA) and gemm_avx2.cpp
// (-mavx2 -mfma, inside a renamed Eigen namespace so the two builds never mix).
#include <Eigen/Core>

namespace isac::policy::GEMM_NS {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMat>;
using Map = Eigen::Map<RowMat>;

void abt(const float* a, const float* b, const float* bias, float* c, int m, int n, int k) {
  Map out(c, m, n);
  out.noalias() = ConstMap(a, m, k) * ConstMap(b, n, k).transpose();
  if (bias != nullptr) out.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(bias, n);
}

void abt_add(const float* a, const float* b, float* c, int m, int n, int k) {
  Map(c, m, n).noalias() += ConstMap(a, m, k) * ConstMap(b, n, k).transpose();
}

void ab(const float* a, const float* b, float* c, int m, int n, int k) {
  Map(c, m, n).noalias() = ConstMap(a, m, k) * ConstMap(b, k, n);
}

// A is k rows of `lda` floats, of which the first m columns are used.
void atb(const float* a, int lda, const float* b, float* c, int m, int n, int k) {
  using Strided = Eigen::Map<const RowMat, 0, Eigen::OuterStride<>>;
  Map(c, m, n).noalias() = Strided(a, k, m, Eigen::OuterStride<>(lda)).transpose() * ConstMap(b, k, n);
}

}  // namespace isac::policy::GEMM_NS
