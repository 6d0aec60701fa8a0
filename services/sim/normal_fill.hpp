// Bulk Gaussian draws: fill_normal writes n standard normal draws of an Rng (as floats or
// doubles), the same draws in the same order as n calls of Rng::normal(), with the ziggurat's
// fast path inlined, its tables looked up once and the generator's state held in registers
// (the noise of the adapted messages not decoded, the shadowing and the RCS draws).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "services/sim/rng.hpp"

namespace isac::sim {

// Writes `n` draws of `rng.normal()` to `out` (float or double: the double draw, converted).
// xoshiro256** steps here on a copy of the state; a draw that misses the fast path is replayed
// from the state before it by Rng::normal() itself, so the stream cannot diverge.
template <typename T>
inline void fill_normal(Rng& rng, T* out, int n) {
  const ZigguratTables& z = ziggurat_tables();
  const std::array<uint64_t, 4> start = rng.state();
  uint64_t s0 = start[0], s1 = start[1], s2 = start[2], s3 = start[3];
  for (int i = 0; i < n; ++i) {
    // Rng::next_u64() on the local words.
    const uint64_t r = s1 * 5;
    const uint64_t bits = ((r << 7) | (r >> 57)) * 9;
    const uint64_t t = s1 << 17;
    const uint64_t n2 = s2 ^ s0, n3 = s3 ^ s1;
    const uint64_t n1 = s1 ^ n2, n0 = s0 ^ n3;
    const int layer = static_cast<int>(bits & 127);
    const double u = static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;  // as in Rng::normal()
    if (std::abs(u) < z.ratio[layer]) [[likely]] {
      out[i] = static_cast<T>(u * z.x[layer]);
      s0 = n0;
      s1 = n1;
      s2 = n2 ^ t;
      s3 = (n3 << 45) | (n3 >> 19);
      continue;
    }
    rng.set_state({s0, s1, s2, s3});
    out[i] = static_cast<T>(rng.normal());
    const std::array<uint64_t, 4> after = rng.state();
    s0 = after[0];
    s1 = after[1];
    s2 = after[2];
    s3 = after[3];
  }
  rng.set_state({s0, s1, s2, s3});
}

}  // namespace isac::sim
