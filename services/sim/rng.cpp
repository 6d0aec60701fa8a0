#include "services/sim/rng.hpp"

namespace isac::sim {

namespace {
constexpr double kZigV = 9.91256303526217e-3;
}  // namespace

ZigguratTables::ZigguratTables() {
  const double f = std::exp(-0.5 * kZigguratEdge * kZigguratEdge);
  x[0] = kZigV / f;
  x[1] = kZigguratEdge;
  x[128] = 0;
  // Layer edges: x[i] = sqrt(-2 ln(V / x[i-1] + exp(-x[i-1]^2 / 2))).
  for (int i = 2; i < 128; ++i) {
    x[i] = std::sqrt(-2.0 * std::log(kZigV / x[i - 1] + std::exp(-0.5 * x[i - 1] * x[i - 1])));
  }
  for (int i = 0; i < 128; ++i) ratio[i] = x[i + 1] / x[i];
}

const ZigguratTables& ziggurat_tables() {
  static const ZigguratTables tables;
  return tables;
}

}  // namespace isac::sim
