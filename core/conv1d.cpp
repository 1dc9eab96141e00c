#include "core/conv1d.h"

#include "core/error.h"
#include "core/gemm.h"
#include "core/parallel.h"

namespace gxl {

namespace {
template <class T>
struct Conv1dState {
  T* col;  // [N * Lout, Cin * K]: row (n, l) holds x[n, :, l*s : l*s + K]
  int64_t N, Cin, L, Cout, K, stride, Lout;
};

// y [N, Cout, Lout] from yr [N * Lout, Cout] (+ bias): the gemm's row-per-position layout to channels-first.
template <class T>
void rows_to_channels(const T* yr, const T* b, T* y, int64_t N, int64_t Cout, int64_t Lout) {
  GXL_PARALLEL_FOR(N * Cout * Lout)
  for (int64_t n = 0; n < N; ++n)
    for (int64_t o = 0; o < Cout; ++o)
      for (int64_t l = 0; l < Lout; ++l)
        y[(n * Cout + o) * Lout + l] = yr[(n * Lout + l) * Cout + o] + (b ? b[o] : T(0));
}

// With Y = col W^T (col [P, CinK], W [Cout, CinK], P = N Lout): dW += gY^T col, dcol = gY W, dx += col2im(dcol),
// db += column sums of gY.
template <class T>
void conv1d_backward(Tape<T>& t, Node<T>& node) {
  const auto& s = Tape<T>::template saved<Conv1dState<T>>(node);
  const int64_t P = s.N * s.Lout, CK = s.Cin * s.K;
  T* gr = t.template alloc<T>(P * s.Cout);  // [P, Cout]
  const T* g = node.grad;
  GXL_PARALLEL_FOR(P * s.Cout)
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t o = 0; o < s.Cout; ++o)
      for (int64_t l = 0; l < s.Lout; ++l) gr[(n * s.Lout + l) * s.Cout + o] = g[(n * s.Cout + o) * s.Lout + l];
  Node<T>& X = t.node(node.in[0]);
  Node<T>& W = t.node(node.in[1]);
  if (W.requires_grad) gemm<T>(true, false, s.Cout, CK, P, 1, gr, s.Cout, s.col, CK, 1, t.grad_of(node.in[1]), CK);
  if (node.n_in > 2 && t.node(node.in[2]).requires_grad) {
    T* gb = t.grad_of(node.in[2]);
    for (int64_t p = 0; p < P; ++p)
      for (int64_t o = 0; o < s.Cout; ++o) gb[o] += gr[p * s.Cout + o];
  }
  if (X.requires_grad) {
    T* dcol = t.template alloc<T>(P * CK);
    gemm<T>(false, false, P, CK, s.Cout, 1, gr, s.Cout, W.val, CK, 0, dcol, CK);
    T* gx = t.grad_of(node.in[0]);
    // col2im: each sample's scatter-add is independent
    GXL_PARALLEL_FOR(P * CK)
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t l = 0; l < s.Lout; ++l) {
        const T* d = dcol + (n * s.Lout + l) * CK;
        for (int64_t c = 0; c < s.Cin; ++c) {
          T* xr = gx + (n * s.Cin + c) * s.L + l * s.stride;
          for (int64_t k = 0; k < s.K; ++k) xr[k] += d[c * s.K + k];
        }
      }
  }
}
}  // namespace

template <class T>
Var<T> conv1d(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int stride) {
  const Shape &sx = x.shape(), &sw = weight.shape();
  GXL_CHECK(sx.nd == 3 && sw.nd == 3 && sx[1] == sw[1], "conv1d: input ", sx.str(), " and weight ", sw.str(),
            " must be [N, Cin, L] and [Cout, Cin, K]");
  GXL_CHECK(stride >= 1 && sx[2] >= sw[2], "conv1d: input length ", sx[2], " shorter than kernel ", sw[2],
            " or stride ", stride, " < 1");
  const int64_t N = sx[0], Cin = sx[1], L = sx[2], Cout = sw[0], K = sw[2], Lout = (L - K) / stride + 1;
  if (bias.valid())
    GXL_CHECK(bias.shape().nd == 1 && bias.shape()[0] == Cout, "conv1d: bias ", bias.shape().str(),
              " does not match Cout ", Cout);
  Tape<T>& tape = *x.tape;
  Var<T> r = bias.valid() ? tape.make("conv1d", Shape{N, Cout, Lout}, {x, weight, bias}, conv1d_backward<T>)
                          : tape.make("conv1d", Shape{N, Cout, Lout}, {x, weight}, conv1d_backward<T>);
  const int64_t P = N * Lout, CK = Cin * K;
  auto& st = tape.template save<Conv1dState<T>>(r);
  st = {tape.template alloc<T>(P * CK), N, Cin, L, Cout, K, stride, Lout};
  const T* xv = x.data();
  T* col = st.col;
  GXL_PARALLEL_FOR(P * CK)  // im2col [P, CinK]
  for (int64_t n = 0; n < N; ++n)
    for (int64_t l = 0; l < Lout; ++l) {
      T* row = col + (n * Lout + l) * CK;
      for (int64_t c = 0; c < Cin; ++c) {
        const T* xr = xv + (n * Cin + c) * L + l * stride;
        for (int64_t k = 0; k < K; ++k) row[c * K + k] = xr[k];
      }
    }
  T* yr = tape.template alloc<T>(P * Cout);
  gemm<T>(false, true, P, Cout, CK, 1, col, CK, weight.data(), CK, 0, yr, Cout);  // [P, Cout] = col W^T
  rows_to_channels<T>(yr, bias.valid() ? bias.data() : nullptr, r.data(), N, Cout, Lout);
  return r;
}

template Var<float> conv1d(const Var<float>&, const Var<float>&, const Var<float>&, int);
template Var<double> conv1d(const Var<double>&, const Var<double>&, const Var<double>&, int);

}  // namespace gxl
