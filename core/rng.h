// Rng: a seeded, counter-based generator. Value k of a stream is a hash of (seed, k), so a dropout mask
// can be drawn in parallel and the whole state is two integers (saved in checkpoints).
#pragma once
#include <cmath>
#include <cstdint>

namespace gxl {

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

struct Rng {
  uint64_t seed = 0;
  uint64_t counter = 0;

  explicit Rng(uint64_t s = 0) : seed(s) {}
  // The k-th 64-bit value after the current position, without advancing.
  uint64_t at(uint64_t k) const { return splitmix64(splitmix64(seed) ^ (counter + k)); }
  uint64_t next_u64() {
    uint64_t v = at(0);
    ++counter;
    return v;
  }
  // Uniform in [0, 1) with 53 bits.
  static double to_unit(uint64_t x) { return double(x >> 11) * (1.0 / 9007199254740992.0); }
  double uniform() { return to_unit(next_u64()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal(double mean = 0, double std = 1) {
    double u1 = uniform(), u2 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return mean + std * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  void skip(uint64_t n) { counter += n; }
};

}  // namespace gxl
