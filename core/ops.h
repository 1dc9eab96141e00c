// The ops of the engine. Each op computes its forward, records a node on the input's tape, and has a
// backward that ADDS into its inputs' gradients. Shapes are row-major; errors name the op and shapes.
// Every function is defined for T = float and T = double (explicit instantiation in the .cpp files; the
// elementwise ops are header templates, core/elementwise.h).
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/elementwise.h"
#include "core/rng.h"
#include "core/tape.h"

namespace gxl {

// ---- arithmetic (core/arithmetic.cpp): numpy broadcasting ----
template <class T>
Var<T> add(const Var<T>& a, const Var<T>& b);
template <class T>
Var<T> sub(const Var<T>& a, const Var<T>& b);
template <class T>
Var<T> mul(const Var<T>& a, const Var<T>& b);
template <class T>
Var<T> div(const Var<T>& a, const Var<T>& b);
template <class T>
Var<T> add_scalar(const Var<T>& a, double s);
template <class T>
Var<T> mul_scalar(const Var<T>& a, double s);

template <class T>
Var<T> operator+(const Var<T>& a, const Var<T>& b) {
  return add(a, b);
}
template <class T>
Var<T> operator-(const Var<T>& a, const Var<T>& b) {
  return sub(a, b);
}
template <class T>
Var<T> operator*(const Var<T>& a, const Var<T>& b) {
  return mul(a, b);
}
template <class T>
Var<T> operator/(const Var<T>& a, const Var<T>& b) {
  return div(a, b);
}
template <class T>
Var<T> operator+(const Var<T>& a, double s) {
  return add_scalar(a, s);
}
template <class T>
Var<T> operator-(const Var<T>& a, double s) {
  return add_scalar(a, -s);
}
template <class T>
Var<T> operator*(const Var<T>& a, double s) {
  return mul_scalar(a, s);
}
template <class T>
Var<T> operator*(double s, const Var<T>& a) {
  return mul_scalar(a, s);
}
template <class T>
Var<T> operator-(const Var<T>& a) {
  return mul_scalar(a, -1.0);
}

// ---- elementwise: relu, exp, log, sqrt, abs, square, defined in core/elementwise.h (included above) ----

// ---- reductions (core/reduce.cpp) ----
// Over the listed axes (negative allowed); keepdim keeps them as size 1. Empty axes = all axes.
template <class T>
Var<T> sum(const Var<T>& x, std::vector<int> axes = {}, bool keepdim = false);
template <class T>
Var<T> mean(const Var<T>& x, std::vector<int> axes = {}, bool keepdim = false);

// ---- shape (core/shape_ops.cpp) ----
template <class T>
Var<T> reshape(const Var<T>& x, const Shape& s);  // one axis may be -1
template <class T>
Var<T> permute(const Var<T>& x, const std::vector<int>& perm);
template <class T>
Var<T> transpose(const Var<T>& x, int a0, int a1);
// x[..., start:start+len, ...] along axis.
template <class T>
Var<T> narrow(const Var<T>& x, int axis, int64_t start, int64_t len);
template <class T>
Var<T> concat(const std::vector<Var<T>>& xs, int axis);
// Rows of a table: table [V, D], indices (n) -> [n, D]. The embedding lookup; backward scatters-adds.
template <class T>
Var<T> index_select(const Var<T>& table, const std::vector<int64_t>& indices);

// ---- matmul (core/matmul.cpp) ----
// a [..., M, K] (or [..., K, M] with ta) times b [..., K, N] (or [..., N, K] with tb). b may be 2-D and
// shared over a's batch axes; otherwise batch axes must match. Every product goes through gemm().
template <class T>
Var<T> matmul(const Var<T>& a, const Var<T>& b, bool ta = false, bool tb = false);

// ---- fused kernels with hand-written backward ----
// x [..., in], weight [out, in], bias [out] or invalid Var -> [..., out] = x W^T + b (core/linear.cpp).
template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& weight, const Var<T>& bias);
// linear of x [lanes, rows, in] whose first `skip` rows of every lane lead to no gradient that matters (a
// detached prefix, e.g. the memory rows of [mem ; c]): backward skips their dx (it stays as it was, zero for a
// fresh buffer). Forward and dW, db are those of linear.
template <class T>
Var<T> linear_skip_rows(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int64_t skip);
// Fused sub-layer pieces (core/linear.cpp), equal to the composite forms bit for bit and drawing the same mask
// from rng, but storing only their output (the mask is regenerated in backward from rng's saved position):
//   linear_relu_dropout = dropout(relu(linear(x, W, b)), p)    (the feed-forward's first half)
//   linear_dropout      = dropout(linear(x, W, b), p)          (o_net and CoreNet.3 before the residual add)
// Their backward turns the node's own gradient into the pre-activation gradient in place.
template <class T>
Var<T> linear_relu_dropout(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double p, Rng& rng,
                           bool training);
template <class T>
Var<T> linear_dropout(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double p, Rng& rng, bool training);
// Softmax over the last axis; mask (optional, no gradient) is added first and broadcasts to x, with
// -inf for hidden entries. A row whose entries are all hidden gives zeros (core/softmax.cpp).
template <class T>
Var<T> softmax(const Var<T>& x, const Var<T>* mask = nullptr);
// Over the last axis, biased variance: gamma * (x - mean) / sqrt(var + eps) + beta (core/layernorm.cpp).
template <class T>
Var<T> layer_norm(const Var<T>& x, const Var<T>& gamma, const Var<T>& beta, double eps = 1e-5);
// Inverted dropout: keeps with probability 1-p and scales by 1/(1-p); the mask is drawn from rng
// (which advances by numel); backward regenerates it from the saved stream position (nothing stored). Identity when
// !training or p == 0 (core/dropout.cpp).
template <class T>
Var<T> dropout(const Var<T>& x, double p, Rng& rng, bool training);
// The keep mask dropout() draws for n elements from rng's current position (shared with the oracle).
inline bool dropout_keep(const Rng& rng, uint64_t k, double p) { return Rng::to_unit(rng.at(k)) >= p; }
// dropout_keep(base, k, p) for many k, as an integer compare the kernels inline: to_unit(x) = (x >> 11) 2^-53
// exactly, so to_unit(x) >= p  <=>  (x >> 11) >= ceil(p 2^53). The same decisions bit for bit.
struct DropMask {
  Rng base;
  uint64_t threshold;
  DropMask(const Rng& r, double p) : base(r), threshold(uint64_t(std::ceil(p * 9007199254740992.0))) {}
  bool keep(uint64_t k) const { return (base.at(k) >> 11) >= threshold; }
};

}  // namespace gxl
