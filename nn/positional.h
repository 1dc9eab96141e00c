// The sinusoidal relative position table of Transformer-XL (docs/model-spec.md §2, docs/specs.md §1.2).
// Row r of the [K, d] table encodes distance p_r = K-1-r (descending), as
// [sin(p_r w_0) .. sin(p_r w_{d/2-1}) | cos(p_r w_0) .. cos(p_r w_{d/2-1})], w_k = 10000^(-2k/d):
// halves concatenated, not interleaved. No parameters.
#pragma once
#include <cmath>
#include <utility>
#include <vector>

#include "core/tape.h"

namespace gxl {

// The table as plain values [K, d]. Every layer of every step asks for the same few K, and K*d sin/cos in
// double, serial, were about 0.5% of a paper-config step (perf), so each thread keeps the last few tables it built.
template <class T>
const std::vector<T>& relative_position_table(int64_t K, int64_t d) {
  struct Entry {
    int64_t K, d;
    std::vector<T> v;
  };
  thread_local std::vector<Entry> cache;  // newest last; a handful of K per run (segments filling memory)
  for (const Entry& e : cache)
    if (e.K == K && e.d == d) return e.v;
  if (cache.size() >= 8) cache.erase(cache.begin());
  std::vector<T> v(size_t(K * d));
  const int64_t half = d / 2;
  std::vector<double> w(static_cast<size_t>(half));
  for (int64_t k = 0; k < half; ++k) w[size_t(k)] = std::pow(10000.0, -2.0 * double(k) / double(d));
  for (int64_t r = 0; r < K; ++r) {
    const double dist = double(K - 1 - r);
    for (int64_t k = 0; k < half; ++k) {
      v[size_t(r * d + k)] = T(std::sin(dist * w[size_t(k)]));
      v[size_t(r * d + half + k)] = T(std::cos(dist * w[size_t(k)]));
    }
  }
  cache.push_back({K, d, std::move(v)});
  return cache.back().v;
}

// The table as a constant input of the tape: [K, d].
template <class T>
Var<T> relative_positions(Tape<T>& tape, int64_t K, int64_t d) {
  return tape.input({K, d}, relative_position_table<T>(K, d).data(), false);
}

}  // namespace gxl
