// softmax over the last axis, with an optional additive mask (-inf hides an entry).
#include <cmath>
#include <limits>

#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
// Per row, y = softmax(x): dx = y * (dy - sum_j y_j dy_j). Hidden entries have y = 0, so they get 0.
template <class T>
void softmax_backward(Tape<T>& t, Node<T>& n) {
  const int64_t R = n.shape.rows(), L = n.shape.back();
  T* gx = t.grad_of(n.in[0]);
  const T *y = n.val, *g = n.grad;
  GXL_PARALLEL_FOR(R * L)
  for (int64_t r = 0; r < R; ++r) {
    const T* yr = y + r * L;
    const T* gr = g + r * L;
    T dot = 0;
    for (int64_t j = 0; j < L; ++j) dot += yr[j] * gr[j];
    T* o = gx + r * L;
    for (int64_t j = 0; j < L; ++j) o[j] += yr[j] * (gr[j] - dot);
  }
}
}  // namespace

template <class T>
Var<T> softmax(const Var<T>& x, const Var<T>* mask) {
  const Shape& s = x.shape();
  GXL_CHECK(s.nd >= 1, "softmax: needs at least one axis");
  const int64_t R = s.rows(), L = s.back();
  Var<T> r = x.tape->make("softmax", s, {x}, softmax_backward<T>);
  const T* xv = x.data();
  T* y = r.data();
  // Broadcast the mask by materialising its offset per element row; masks are small (e.g. [Q, K]).
  const T* mv = nullptr;
  int64_t ms[kMaxDims] = {};
  if (mask) {
    GXL_CHECK(mask->tape == x.tape, "softmax: mask lives on another tape");
    Shape b = broadcast_shapes("softmax mask", s, mask->shape());
    GXL_CHECK(b == s, "softmax: mask ", mask->shape().str(), " does not broadcast to input ", s.str());
    broadcast_strides(mask->shape(), s, ms);
    mv = mask->data();
  }
  const int nd = s.nd;
  GXL_PARALLEL_FOR(R * L)
  for (int64_t r0 = 0; r0 < R; ++r0) {
    const T* xr = xv + r0 * L;
    T* yr = y + r0 * L;
    int64_t moff = 0;
    if (mv) {  // row index -> mask offset through the broadcast strides of the leading axes
      int64_t rem = r0;
      for (int ax = nd - 2; ax >= 0; --ax) {
        moff += (rem % s.d[ax]) * ms[ax];
        rem /= s.d[ax];
      }
    }
    T mx = -std::numeric_limits<T>::infinity();
    for (int64_t j = 0; j < L; ++j) {
      T v = xr[j] + (mv ? mv[moff + j * ms[nd - 1]] : T(0));
      yr[j] = v;
      mx = v > mx ? v : mx;
    }
    if (mx == -std::numeric_limits<T>::infinity()) {  // every entry hidden
      for (int64_t j = 0; j < L; ++j) yr[j] = 0;
      continue;
    }
    T z = 0;
    for (int64_t j = 0; j < L; ++j) {
      yr[j] = std::exp(yr[j] - mx);
      z += yr[j];
    }
    const T inv = T(1) / z;
    for (int64_t j = 0; j < L; ++j) yr[j] *= inv;
  }
  return r;
}

template Var<float> softmax(const Var<float>&, const Var<float>*);
template Var<double> softmax(const Var<double>&, const Var<double>*);

}  // namespace gxl
