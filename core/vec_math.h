// Branch-free float math for inner loops that must vectorise (softmax rows).
// Contract: exp_nonpos(x) = exp(x) for x <= 0 (inputs below -87 are clamped, giving ~1.6e-38 instead of a
// denormal or 0; -inf therefore gives ~1.6e-38, not 0, so callers mask hidden entries themselves). Float: Cephes
// expf (range reduction by ln 2, degree-6 polynomial, about 1 ulp), no branches, so `#pragma omp simd` loops
// vectorise. Double keeps std::exp: the double gradient checks and schedules compare exactly.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace gxl {

inline float exp_nonpos(float x) {
  x = x < -87.0f ? -87.0f : x;
  const float n = std::floor(x * 1.44269504088896341f + 0.5f);
  const float r = x - n * 0.693359375f + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const uint32_t bits = uint32_t(int32_t(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}
inline double exp_nonpos(double x) { return std::exp(x); }

// x[j] = exp(x[j] - m) for j < n (every x[j] <= m); returns the sum of the new x. Softmax rows are a few hundred
// long, and a compiler's scalar epilogue of up to 15 exps cost about as much as the vector body; so whole 16-wide
// blocks run in the vector loop and the tail goes through one padded 16-wide block. Deterministic: the forward
// and the backward's recomputation of a row get the same bits.
inline float exp_shift_sum(float* x, int64_t n, float m) {
  constexpr int64_t W = 16;
  const int64_t nb = n - n % W;
  float z = 0;
#pragma omp simd reduction(+ : z)
  for (int64_t j = 0; j < nb; ++j) {
    x[j] = exp_nonpos(x[j] - m);
    z += x[j];
  }
  if (nb < n) {
    const int64_t t = n - nb;
    float buf[W];
    for (int64_t k = 0; k < W; ++k) buf[k] = k < t ? x[nb + k] - m : 0.0f;
#pragma omp simd
    for (int64_t k = 0; k < W; ++k) buf[k] = exp_nonpos(buf[k]);
    for (int64_t k = 0; k < t; ++k) {
      x[nb + k] = buf[k];
      z += buf[k];
    }
  }
  return z;
}
inline double exp_shift_sum(double* x, int64_t n, double m) {
  double z = 0;
  for (int64_t j = 0; j < n; ++j) {
    x[j] = std::exp(x[j] - m);
    z += x[j];
  }
  return z;
}

}  // namespace gxl
