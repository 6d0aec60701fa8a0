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

// Draws as Rng::normal(): xoshiro256** steps here on a copy of the state, the fast path inline,
// the wedge and the tail by Rng::finish_slow_draw on the same words.
// A run of fill_normal calls on one generator: its four words stay in the filler (in
// registers, where the calls inline) from construction to finish(), which writes them back.
// The draws are those of Rng::normal(), in call order; the generator must not be used in
// between.
class NormalFiller {
 public:
  explicit NormalFiller(Rng& rng) : rng_(rng), z_(ziggurat_tables()) {
    const std::array<uint64_t, 4> start = rng.state();
    s0_ = start[0];
    s1_ = start[1];
    s2_ = start[2];
    s3_ = start[3];
  }

  // Writes `n` draws of Rng::normal() to `out` (float or double: the double draw, converted).
  template <typename T>
  void fill(T* out, int n) {
    uint64_t s0 = s0_, s1 = s1_, s2 = s2_, s3 = s3_;
    // Rng::next_u64() on the local words.
    const auto next_u64 = [&]() {
      const uint64_t r = s1 * 5;
      const uint64_t bits = ((r << 7) | (r >> 57)) * 9;
      const uint64_t t = s1 << 17;
      s2 ^= s0;
      s3 ^= s1;
      s1 ^= s2;
      s0 ^= s3;
      s2 ^= t;
      s3 = (s3 << 45) | (s3 >> 19);
      return bits;
    };
    for (int i = 0; i < n;) {
      const uint64_t bits = next_u64();
      const int layer = static_cast<int>(bits & 127);
      const double u = Rng::signed_unit_of(bits);
      if (std::abs(u) < z_.ratio[layer]) [[likely]] {
        out[i++] = static_cast<T>(u * z_.x[layer]);
        continue;
      }
      double value;
      if (Rng::finish_slow_draw(z_, layer, u, next_u64, value)) out[i++] = static_cast<T>(value);
    }
    s0_ = s0;
    s1_ = s1;
    s2_ = s2;
    s3_ = s3;
  }

  // Writes the state back to the generator.
  void finish() { rng_.set_state({s0_, s1_, s2_, s3_}); }

 private:
  Rng& rng_;
  const ZigguratTables& z_;
  uint64_t s0_, s1_, s2_, s3_;
};

// Writes `n` draws of `rng.normal()` to `out` (float or double), as NormalFiller::fill.
template <typename T>
inline void fill_normal(Rng& rng, T* out, int n) {
  NormalFiller filler(rng);
  filler.fill(out, n);
  filler.finish();
}

}  // namespace isac::sim
