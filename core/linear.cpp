// linear: y = x W^T + b, the PyTorch nn.Linear contract, as one fused node.
#include "core/gemm.h"
#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
// x [R, in], W [out, in], dy [R, out]:
//   dx += dy W,  dW += dy^T x,  db += sum_rows dy.
template <class T>
void linear_backward(Tape<T>& t, Node<T>& n) {
  const int64_t R = n.iarg[0], In = n.iarg[1], Out = n.iarg[2];
  Node<T>& X = t.node(n.in[0]);
  Node<T>& W = t.node(n.in[1]);
  const T* g = n.grad;
  if (X.requires_grad) gemm<T>(false, false, R, In, Out, 1, g, Out, W.val, In, 1, t.grad_of(n.in[0]), In);
  if (W.requires_grad) gemm<T>(true, false, Out, In, R, 1, g, Out, X.val, In, 1, t.grad_of(n.in[1]), In);
  if (n.n_in > 2 && t.node(n.in[2]).requires_grad) {
    T* gb = t.grad_of(n.in[2]);
    GXL_PARALLEL_FOR(R * Out)
    for (int64_t o = 0; o < Out; ++o) {
      T s = 0;
      for (int64_t r = 0; r < R; ++r) s += g[r * Out + o];
      gb[o] += s;
    }
  }
}
}  // namespace

template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& weight, const Var<T>& bias) {
  const Shape &sx = x.shape(), &sw = weight.shape();
  GXL_CHECK(sw.nd == 2, "linear: weight must be [out, in], got ", sw.str());
  GXL_CHECK(sx.nd >= 1 && sx.back() == sw.d[1], "linear: input ", sx.str(), " does not end in in_features ", sw.d[1],
            " of weight ", sw.str());
  const int64_t In = sw.d[1], Out = sw.d[0], R = sx.rows();
  if (bias.valid())
    GXL_CHECK(bias.shape().nd == 1 && bias.shape().d[0] == Out, "linear: bias ", bias.shape().str(),
              " does not match out_features ", Out);
  Shape out = sx;
  out.d[out.nd - 1] = Out;
  Var<T> r = bias.valid() ? x.tape->make("linear", out, {x, weight, bias}, linear_backward<T>)
                          : x.tape->make("linear", out, {x, weight}, linear_backward<T>);
  Node<T>& n = r.tape->node(r);
  n.iarg[0] = R;
  n.iarg[1] = In;
  n.iarg[2] = Out;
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

template Var<float> linear(const Var<float>&, const Var<float>&, const Var<float>&);
template Var<double> linear(const Var<double>&, const Var<double>&, const Var<double>&);

}  // namespace gxl
