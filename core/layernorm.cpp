// layer_norm over the last axis, biased variance, affine (the PyTorch nn.LayerNorm contract).
#include <algorithm>
#include <cmath>

#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
template <class T>
struct LayerNormState {
  const T* mean;  // [R]
  const T* rstd;  // [R]: 1/sqrt(var + eps)
};

// xh = (x - mean) * rstd.
// With t = gamma * dy: dx = rstd * (t - mean(t) - xh * mean(t * xh)); dgamma += dy * xh; dbeta += dy.
template <class T>
void layer_norm_backward(Tape<T>& t, Node<T>& n) {
  const int64_t R = n.shape.rows(), D = n.shape.back();
  Node<T>& X = t.node(n.in[0]);
  Node<T>& G = t.node(n.in[1]);
  Node<T>& B = t.node(n.in[2]);
  const LayerNormState<T>& st = Tape<T>::template saved<LayerNormState<T>>(n);
  const T* mean = st.mean;
  const T* rstd = st.rstd;
  const T *x = X.val, *gamma = G.val, *dy = n.grad;
  if (X.requires_grad) {
    bool fresh = false;  // a first writer assigns instead of adding to a zero fill
    T* dx = t.grad_of(n.in[0], fresh);
    GXL_PARALLEL_FOR(R * D)
    for (int64_t r = 0; r < R; ++r) {
      const T* xr = x + r * D;
      const T* gr = dy + r * D;
      T mt = 0, mtx = 0;
      for (int64_t j = 0; j < D; ++j) {
        T xh = (xr[j] - mean[r]) * rstd[r];
        T tj = gamma[j] * gr[j];
        mt += tj;
        mtx += tj * xh;
      }
      mt /= T(D);
      mtx /= T(D);
      T* o = dx + r * D;
      for (int64_t j = 0; j < D; ++j) {
        T xh = (xr[j] - mean[r]) * rstd[r];
        const T v = rstd[r] * (gamma[j] * gr[j] - mt - xh * mtx);
        o[j] = fresh ? v : o[j] + v;
      }
    }
  }
  if (G.requires_grad || B.requires_grad) {
    T* dg = G.requires_grad ? t.grad_of(n.in[1]) : nullptr;
    T* db = B.requires_grad ? t.grad_of(n.in[2]) : nullptr;
    // Column sums in blocks of 64 columns walked row by row (contiguous reads); each column still sums over
    // r = 0, 1, ... from 0. A thread owns its blocks' accumulators.
    constexpr int64_t kCols = 64;
    const int64_t blocks = (D + kCols - 1) / kCols;
    GXL_PARALLEL_FOR(R * D)
    for (int64_t blk = 0; blk < blocks; ++blk) {
      const int64_t j0 = blk * kCols, w = std::min(kCols, D - j0);
      T sg[kCols] = {}, sb[kCols] = {};
      for (int64_t r = 0; r < R; ++r) {
        const T* gr = dy + r * D + j0;
        const T* xr = x + r * D + j0;
        for (int64_t c = 0; c < w; ++c) {
          const T g = gr[c];
          sg[c] += g * (xr[c] - mean[r]) * rstd[r];
          sb[c] += g;
        }
      }
      for (int64_t c = 0; c < w; ++c) {
        if (dg) dg[j0 + c] += sg[c];
        if (db) db[j0 + c] += sb[c];
      }
    }
  }
}
}  // namespace

template <class T>
Var<T> layer_norm(const Var<T>& x, const Var<T>& gamma, const Var<T>& beta, double eps) {
  const Shape& s = x.shape();
  const int64_t D = s.back(), R = s.rows();
  GXL_CHECK(gamma.shape().nd == 1 && gamma.shape().d[0] == D && beta.shape() == gamma.shape(), "layer_norm: gamma ",
            gamma.shape().str(), " and beta ", beta.shape().str(), " must both be [", D, "] for input ", s.str());
  Var<T> r = x.tape->make("layer_norm", s, {x, gamma, beta}, layer_norm_backward<T>);
  T* mean = r.tape->alloc(R);
  T* rstd = r.tape->alloc(R);
  LayerNormState<T>& st = r.tape->template save<LayerNormState<T>>(r);
  st.mean = mean;
  st.rstd = rstd;
  const T *xv = x.data(), *g = gamma.data(), *b = beta.data();
  T* y = r.data();
  GXL_PARALLEL_FOR(R * D)
  for (int64_t i = 0; i < R; ++i) {
    const T* xr = xv + i * D;
    T m = 0;
    for (int64_t j = 0; j < D; ++j) m += xr[j];
    m /= T(D);
    T v = 0;
    for (int64_t j = 0; j < D; ++j) v += (xr[j] - m) * (xr[j] - m);
    v /= T(D);
    const T rs = T(1) / std::sqrt(v + T(eps));
    mean[i] = m;
    rstd[i] = rs;
    T* yr = y + i * D;
    for (int64_t j = 0; j < D; ++j) yr[j] = (xr[j] - m) * rs * g[j] + b[j];
  }
  return r;
}

template Var<float> layer_norm(const Var<float>&, const Var<float>&, const Var<float>&, double);
template Var<double> layer_norm(const Var<double>&, const Var<double>&, const Var<double>&, double);

}  // namespace gxl
