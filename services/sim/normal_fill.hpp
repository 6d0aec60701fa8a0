// Bulk Gaussian draws: fill_normal writes n standard normal draws of an Rng as floats, the
// same draws in the same order as n calls of Rng::normal(), with the ziggurat's fast path
// inlined and its tables looked up once (the noise of the adapted messages not decoded).
#pragma once

#include <cmath>
#include <cstdint>

#include "services/sim/rng.hpp"

namespace isac::sim {

// Writes `n` draws of `rng.normal()` to `out` as floats. A draw that misses the fast path is
// replayed from the state before it by Rng::normal() itself, so the stream cannot diverge.
inline void fill_normal(Rng& rng, float* out, int n) {
  const ZigguratTables& z = ziggurat_tables();
  for (int i = 0; i < n; ++i) {
    const auto before = rng.state();
    const uint64_t bits = rng.next_u64();
    const int layer = static_cast<int>(bits & 127);
    const double u = static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;  // as in Rng::normal()
    if (std::abs(u) < z.ratio[layer]) {
      out[i] = static_cast<float>(u * z.x[layer]);
      continue;
    }
    rng.set_state(before);
    out[i] = static_cast<float>(rng.normal());
  }
}

}  // namespace isac::sim
