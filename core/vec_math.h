// Float exp for softmax rows, 16 lanes at a time so that the row loops run as vector code.
// Contract: vec::exp_nonpos(x) = exp(x) for x <= 0 (inputs below -87 are clamped, giving ~1.6e-38 instead of a
// denormal or 0; -inf therefore gives ~1.6e-38, not 0, so callers mask hidden entries themselves). Cephes expf:
// range reduction by ln 2, degree-6 polynomial, about 1 ulp. Double keeps std::exp (exp_shift_sum(double*)): the
// double gradient checks and schedules compare exactly.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace gxl {

namespace vec {
// 16 floats as one GCC vector: one AVX-512 register here, split by the compiler on narrower machines. Explicit,
// because GCC 12 leaves a loop of scalar exps scalar (it reports the loop vectorised and emits scalar code).
typedef float f16 __attribute__((vector_size(64)));
typedef int32_t i16 __attribute__((vector_size(64)));

// Cephes expf on 16 lanes (floor written as truncate-and-correct).
inline f16 exp_nonpos(f16 x) {
  x = x < -87.0f ? f16{} - 87.0f : x;
  const f16 y = x * 1.44269504088896341f + 0.5f;
  i16 ni = __builtin_convertvector(y, i16);    // truncates toward zero
  ni += __builtin_convertvector(ni, f16) > y;  // true is -1: floor for negative y
  const f16 n = __builtin_convertvector(ni, f16);
  const f16 r = x - n * 0.693359375f + n * 2.12194440e-4f;
  f16 p = r * 1.9875691500e-4f + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  return p * reinterpret_cast<f16>((ni + 127) << 23);
}
}  // namespace vec

// Softmax numerator of a row: x[j] = exp(x[j] - m) for j < n, where m = max of x[0..n); returns the sum (>= 1).
// 16 lanes at a time; the tail is one more block padded with -87 (exp ~1.6e-38: nothing against a sum >= 1).
// The lane sums are added in a fixed order, so the backward's recomputation of a row gets the forward's bits.
inline float exp_shift_sum(float* x, int64_t n, float m) {
  constexpr int64_t W = 16;
  vec::f16 acc{};
  int64_t j = 0;
  for (; j + W <= n; j += W) {
    vec::f16 v;
    std::memcpy(&v, x + j, sizeof v);
    v = vec::exp_nonpos(v - m);
    std::memcpy(x + j, &v, sizeof v);
    acc += v;
  }
  if (j < n) {
    vec::f16 v = vec::f16{} - 87.0f;
    for (int64_t k = 0; k < n - j; ++k) v[k] = x[j + k] - m;
    v = vec::exp_nonpos(v);
    std::memcpy(x + j, &v, sizeof(float) * size_t(n - j));
    acc += v;
  }
  float z = 0;
  for (int k = 0; k < W; ++k) z += acc[k];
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
