// The sinusoidal relative position table of Transformer-XL (spec §2.3, specs.md §1.2).
// Row r of the [K, d] table encodes distance p_r = K-1-r (descending), as
// [sin(p_r w_0) .. sin(p_r w_{d/2-1}) | cos(p_r w_0) .. cos(p_r w_{d/2-1})], w_k = 10000^(-2k/d):
// halves concatenated, not interleaved. No parameters.
#pragma once
#include <cmath>

#include "core/tape.h"

namespace gxl {

template <class T>
Var<T> relative_positions(Tape<T>& tape, int64_t K, int64_t d) {
  Var<T> p = tape.zeros({K, d});
  T* v = p.data();
  const int64_t half = d / 2;
  for (int64_t r = 0; r < K; ++r) {
    const double dist = double(K - 1 - r);
    for (int64_t k = 0; k < half; ++k) {
      const double w = std::pow(10000.0, -2.0 * double(k) / double(d));
      v[r * d + k] = T(std::sin(dist * w));
      v[r * d + half + k] = T(std::cos(dist * w));
    }
  }
  return p;
}

}  // namespace gxl
