// Rng: a small, fast, portable random generator (xoshiro256** seeded by splitmix64) with
// uniform and Gaussian draws. Results are identical on every platform and library version,
// unlike std::normal_distribution. Streams are derived from (seed, stream ids), never global.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace isac::sim {

// splitmix64 step: used to derive seeds and stream keys.
inline uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Mixes a base seed with up to three stream ids (e.g. seed, episode, UAV id) into one seed.
inline uint64_t derive_seed(uint64_t seed, uint64_t a = 0, uint64_t b = 0, uint64_t c = 0) {
  uint64_t x = seed;
  uint64_t h = splitmix64(x);
  x = h ^ (a + 0x632BE59BD9B4E019ull);
  h = splitmix64(x);
  x = h ^ (b + 0x8CB92BA72F3D8DD7ull);
  h = splitmix64(x);
  x = h ^ (c + 0xAEF17502108EF2D9ull);
  return splitmix64(x);
}

// The 128-layer ziggurat's base layer edge r (Doornik's ZIGNOR).
inline constexpr double kZigguratEdge = 3.442619855899;

// Tables of the 128-layer ziggurat for standard normal draws (Doornik's ZIGNOR).
struct ZigguratTables {
  double x[129];
  double ratio[128];
  ZigguratTables();
};
// The tables, built once (deterministically) on first use.
const ZigguratTables& ziggurat_tables();

// xoshiro256** generator with Gaussian draws by the ziggurat method.
class Rng {
 public:
  // Seeds the four state words from `seed` through splitmix64.
  explicit Rng(uint64_t seed = 0) { reseed(seed); }

  // Restarts the stream from `seed`.
  void reseed(uint64_t seed) {
    uint64_t x = seed;
    for (auto& w : s_) w = splitmix64(x);
  }

  // Next 64 random bits.
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // The uniform in [0, 1) that a 64-bit word gives (its top 53 bits).
  static double unit_of(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }
  // The ziggurat's uniform in [-1, 1) of a word (its top 53 bits; the low 7 pick the layer).
  static double signed_unit_of(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0; }

  // Uniform in [0, 1).
  double uniform() { return unit_of(next_u64()); }
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  uint32_t below(uint32_t n) { return static_cast<uint32_t>((static_cast<uint64_t>(next_u64() >> 32) * n) >> 32); }
  // Standard normal draw (ziggurat; about 98.8 % of draws take the fast path).
  double normal() {
    static const ZigguratTables& z = ziggurat_tables();
    for (;;) {
      const uint64_t bits = next_u64();
      const int layer = static_cast<int>(bits & 127);
      const double u = signed_unit_of(bits);
      if (std::abs(u) < z.ratio[layer]) return u * z.x[layer];
      double value;
      if (finish_slow_draw(
              z, layer, u, [this] { return next_u64(); }, value))
        return value;
    }
  }

  // normal()'s draw past a word (layer, u) that missed the fast path, with the stream's next
  // words from `next_word` (a callable giving the next 64 bits; NormalFiller passes its own):
  // the tail in the base layer, else the wedge with the next word as its uniform. Returns
  // whether the draw was accepted, its value in `value`; a rejected draw starts over with the
  // next word.
  template <typename NextWord>
  static bool finish_slow_draw(const ZigguratTables& z, int layer, double u, NextWord&& next_word, double& value) {
    if (layer == 0) {
      value = tail(next_word, u < 0);
      return true;
    }
    const double x = u * z.x[layer];
    value = x;
    return wedge_accepts(z, layer, x, unit_of(next_word()));
  }

  // The ziggurat's wedge test for x in layer `layer` (>= 1) and a uniform draw w:
  // f1 + w (f0 - f1) < 1 with f0 = std::exp(-0.5 (x_l^2 - x^2)), f1 = std::exp(-0.5 (x_{l+1}^2 - x^2)).
  // Where both exponents are below 1/4 in size, their third-order Taylor polynomials with the
  // remainder bound |a|^4 / 24 e^max(a, 0) enclose the left side; when the enclosure is more than
  // 1e-9 from 1 (std::exp's last bits and the rounding move it by about 1e-15), that settles it
  // without the exps. Otherwise, and for the few cases in the margin, it evaluates them.
  static bool wedge_accepts(const ZigguratTables& z, int layer, double x, double w) {
    const double a0 = -0.5 * (z.x[layer] * z.x[layer] - x * x);
    const double a1 = -0.5 * (z.x[layer + 1] * z.x[layer + 1] - x * x);
    if (std::abs(a0) < 0.25 && std::abs(a1) < 0.25) {
      const double p0 = 1 + a0 * (1 + a0 * (0.5 + a0 * (1.0 / 6)));
      const double p1 = 1 + a1 * (1 + a1 * (0.5 + a1 * (1.0 / 6)));
      const double e0 = a0 * a0 * a0 * a0 * (1.0 / 24);     // a0 <= 0: e^max(a0, 0) = 1
      const double e1 = a1 * a1 * a1 * a1 * (1.2841 / 24);  // a1 < 1/4: e^a1 < 1.2841
      // f1 (1 - w) + w f0 grows with f0 and f1 (0 <= w < 1).
      const double low = (p1 - e1) * (1 - w) + w * (p0 - e0);
      const double high = (p1 + e1) * (1 - w) + w * (p0 + e0);
      if (high < 1 - 1e-9) return true;
      if (low > 1 + 1e-9) return false;
    }
    const double f0 = std::exp(a0);
    const double f1 = std::exp(a1);
    return f1 + w * (f0 - f1) < 1.0;
  }
  // Normal with the given mean and standard deviation.
  double normal(double mean, double std) { return mean + std * normal(); }

  // Full state, for checkpoints.
  std::array<uint64_t, 4> state() const { return s_; }
  // Restores a state returned by state().
  void set_state(const std::array<uint64_t, 4>& words) { s_ = words; }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  // A draw from the normal tail beyond the base layer's edge, with the words of `next_word`.
  template <typename NextWord>
  static double tail(NextWord&& next_word, bool negative) {
    const auto unit_above_zero = [&] {
      double u = 0;
      while (u <= 0) u = unit_of(next_word());
      return u;
    };
    double x, y;
    do {
      const double u1 = unit_above_zero();
      const double u2 = unit_above_zero();
      x = -std::log(u1) / kZigguratEdge;
      y = -std::log(u2);
    } while (y + y < x * x);
    return negative ? -kZigguratEdge - x : kZigguratEdge + x;
  }
  std::array<uint64_t, 4> s_{};
};

}  // namespace isac::sim
