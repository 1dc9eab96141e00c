// linear: y = x W^T + b, the PyTorch nn.Linear contract, as one fused node; and the two fused variants of the
// Transformer's sub-layers, which keep only their output (the pre-activation and the dropout mask are not
// stored: the mask is regenerated from the counter-based Rng, the ReLU gate is read off the output).
#include <algorithm>

#include "core/gemm.h"
#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
// Every linear node's saved state; the fused variants fill the dropout part.
struct LinearState {
  int64_t R, In, Out;
  int64_t lane_rows, skip;  // linear_skip_rows: per lane of lane_rows rows, rows [0, skip) get no dx
  uint64_t seed, counter;   // the Rng at the dropout draw
  double p;                 // dropout probability (0 = none)
};

// x [R, in], W [out, in], g = dL/d(x W^T + b) [R, out]:
//   dx += g W,  dW += g^T x,  db += sum_rows g.
template <class T>
void linear_backward_from(Tape<T>& t, Node<T>& n, const T* g) {
  const LinearState& st = Tape<T>::template saved<LinearState>(n);
  const int64_t R = st.R, In = st.In, Out = st.Out;
  Node<T>& X = t.node(n.in[0]);
  Node<T>& W = t.node(n.in[1]);
  const int64_t lane_rows = st.lane_rows, skip = st.skip;
  if (X.requires_grad && skip > 0) {
    T* gx = t.grad_of(n.in[0]);
    for (int64_t r0 = 0; r0 < R; r0 += lane_rows)  // [lane_rows - skip, out] x [out, in] per lane
      gemm<T>(false, false, lane_rows - skip, In, Out, 1, g + (r0 + skip) * Out, Out, W.val, In, 1,
              gx + (r0 + skip) * In, In);
  } else if (X.requires_grad) {
    bool fresh = false;  // a first writer overwrites (beta 0): no zero fill, no read of zeros
    T* gx = t.grad_of(n.in[0], fresh);
    gemm<T>(false, false, R, In, Out, 1, g, Out, W.val, In, fresh ? 0 : 1, gx, In);
  }
  if (W.requires_grad) gemm<T>(true, false, Out, In, R, 1, g, Out, X.val, In, 1, t.grad_of(n.in[1]), In);
  if (n.n_in > 2 && t.node(n.in[2]).requires_grad) {
    // column sums of g [R, Out] in blocks of 64 columns walked row by row (contiguous reads); each column's
    // sum still runs over r = 0, 1, ... from 0, as a per-column loop would
    T* gb = t.grad_of(n.in[2]);
    constexpr int64_t kCols = 64;
    const int64_t blocks = (Out + kCols - 1) / kCols;
    GXL_PARALLEL_FOR(R * Out)
    for (int64_t blk = 0; blk < blocks; ++blk) {
      const int64_t o0 = blk * kCols, w = std::min(kCols, Out - o0);
      T s[kCols] = {};
      for (int64_t r = 0; r < R; ++r) {
        const T* gr = g + r * Out + o0;
        for (int64_t c = 0; c < w; ++c) s[c] += gr[c];
      }
      for (int64_t c = 0; c < w; ++c) gb[o0 + c] += s[c];
    }
  }
}

template <class T>
void linear_backward(Tape<T>& t, Node<T>& n) {
  linear_backward_from(t, n, n.grad);
}

// The Rng stream position of a fused node's dropout draw.
inline Rng saved_rng(const LinearState& st) {
  Rng r(st.seed);
  r.counter = st.counter;
  return r;
}

// y = relu(pre) * sc with sc in {0, k}: dpre = dy * sc * [pre > 0] = dy * k * [y > 0] (sc = 0 gives y = 0).
// The node's own gradient is dead after this backward, so it is turned into dpre in place.
template <class T>
void linear_relu_dropout_backward(Tape<T>& t, Node<T>& n) {
  const int64_t N = n.shape.numel();
  const double p = Tape<T>::template saved<LinearState>(n).p;
  const T k = p > 0 ? T(1.0 / (1.0 - p)) : T(1);
  const T* y = n.val;
  T* g = n.grad;
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) g[i] = y[i] > T(0) ? g[i] * k : T(0);
  linear_backward_from(t, n, g);
}

// y = lin * sc: dlin = dy * sc, the mask regenerated from the saved stream position; in place as above.
template <class T>
void linear_dropout_backward(Tape<T>& t, Node<T>& n) {
  const int64_t N = n.shape.numel();
  const LinearState& st = Tape<T>::template saved<LinearState>(n);
  const double p = st.p;
  const T k = T(1.0 / (1.0 - p));
  const DropMask mask(saved_rng(st), p);
  T* g = n.grad;
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) g[i] = mask.keep(uint64_t(i)) ? g[i] * k : T(0);
  linear_backward_from(t, n, g);
}

// The node's saved state is returned through st for the variants to complete.
template <class T>
Var<T> linear_node(const char* op, const Var<T>& x, const Var<T>& weight, const Var<T>& bias,
                   typename Node<T>::BackwardFn bw, LinearState*& st) {
  const Shape &sx = x.shape(), &sw = weight.shape();
  GXL_CHECK(sw.nd == 2, op, ": weight must be [out, in], got ", sw.str());
  GXL_CHECK(sx.nd >= 1 && sx.back() == sw.d[1], op, ": input ", sx.str(), " does not end in in_features ", sw.d[1],
            " of weight ", sw.str());
  const int64_t In = sw.d[1], Out = sw.d[0], R = sx.rows();
  if (bias.valid())
    GXL_CHECK(bias.shape().nd == 1 && bias.shape().d[0] == Out, op, ": bias ", bias.shape().str(),
              " does not match out_features ", Out);
  Shape out = sx;
  out.d[out.nd - 1] = Out;
  Var<T> r = bias.valid() ? x.tape->make(op, out, {x, weight, bias}, bw) : x.tape->make(op, out, {x, weight}, bw);
  st = &r.tape->template save<LinearState>(r);
  st->R = R;
  st->In = In;
  st->Out = Out;
  T* y = r.data();
  if (bias.valid()) {  // y = b, then y += x W^T: the bias costs one pass instead of a separate node
    const T* b = bias.data();
    GXL_PARALLEL_FOR(R * Out)
    for (int64_t i = 0; i < R; ++i)
      for (int64_t o = 0; o < Out; ++o) y[i * Out + o] = b[o];
  }
  gemm<T>(false, true, R, Out, In, 1, x.data(), In, weight.data(), In, bias.valid() ? 1 : 0, y, Out);
  return r;
}

// Records the stream position in the state and advances the stream by numel, as dropout() does.
inline void take_mask(LinearState& st, int64_t numel, double p, Rng& rng) {
  st.seed = rng.seed;
  st.counter = rng.counter;
  st.p = p;
  rng.skip(uint64_t(numel));
}
}  // namespace

template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& weight, const Var<T>& bias) {
  LinearState* st = nullptr;
  return linear_node("linear", x, weight, bias, linear_backward<T>, st);
}

template <class T>
Var<T> linear_skip_rows(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int64_t skip) {
  const Shape& sx = x.shape();
  GXL_CHECK(sx.nd == 3 && skip >= 0 && skip <= sx[1],
            "linear_skip_rows: input must be [lanes, rows, in] with 0 <= ", "skip <= rows; got ", sx.str(), ", skip ",
            skip);
  LinearState* st = nullptr;
  Var<T> r = linear_node("linear", x, weight, bias, linear_backward<T>, st);
  st->lane_rows = sx[1];
  st->skip = sx[1] > 0 ? skip : 0;
  return r;
}

template <class T>
Var<T> linear_relu_dropout(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double p, Rng& rng,
                           bool training) {
  GXL_CHECK(p >= 0.0 && p < 1.0, "linear_relu_dropout: p must be in [0, 1), got ", p);
  const bool drop = training && p > 0;
  LinearState* st = nullptr;
  Var<T> r = linear_node("linear_relu_dropout", x, weight, bias, linear_relu_dropout_backward<T>, st);
  Node<T>& n = r.tape->node(r);
  const DropMask mask(rng, p);
  if (drop) take_mask(*st, n.shape.numel(), p, rng);
  const int64_t N = n.shape.numel();
  const T k = drop ? T(1.0 / (1.0 - p)) : T(1);
  T* y = n.val;
  // [N]: relu then the same mask dropout() would draw at this stream position
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) {
    const T a = y[i] > T(0) ? y[i] : T(0);
    y[i] = drop ? a * (mask.keep(uint64_t(i)) ? k : T(0)) : a;
  }
  return r;
}

template <class T>
Var<T> linear_dropout(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double p, Rng& rng, bool training) {
  GXL_CHECK(p >= 0.0 && p < 1.0, "linear_dropout: p must be in [0, 1), got ", p);
  if (!training || p == 0) return linear(x, weight, bias);
  LinearState* st = nullptr;
  Var<T> r = linear_node("linear_dropout", x, weight, bias, linear_dropout_backward<T>, st);
  Node<T>& n = r.tape->node(r);
  const DropMask mask(rng, p);
  take_mask(*st, n.shape.numel(), p, rng);
  const int64_t N = n.shape.numel();
  const T k = T(1.0 / (1.0 - p));
  T* y = n.val;
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) y[i] *= mask.keep(uint64_t(i)) ? k : T(0);
  return r;
}

template Var<float> linear(const Var<float>&, const Var<float>&, const Var<float>&);
template Var<double> linear(const Var<double>&, const Var<double>&, const Var<double>&);
template Var<float> linear_skip_rows(const Var<float>&, const Var<float>&, const Var<float>&, int64_t);
template Var<double> linear_skip_rows(const Var<double>&, const Var<double>&, const Var<double>&, int64_t);
template Var<float> linear_relu_dropout(const Var<float>&, const Var<float>&, const Var<float>&, double, Rng&, bool);
template Var<double> linear_relu_dropout(const Var<double>&, const Var<double>&, const Var<double>&, double, Rng&,
                                         bool);
template Var<float> linear_dropout(const Var<float>&, const Var<float>&, const Var<float>&, double, Rng&, bool);
template Var<double> linear_dropout(const Var<double>&, const Var<double>&, const Var<double>&, double, Rng&, bool);

}  // namespace gxl
