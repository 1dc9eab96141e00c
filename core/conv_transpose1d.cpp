#include "core/conv_transpose1d.h"

#include "core/error.h"
#include "core/gemm.h"
#include "core/parallel.h"

namespace gxl {

namespace {
template <class T>
struct ConvTranspose1dState {
  T* xr;  // [N * L, Cin]: x with positions as rows
  int64_t N, Cin, L, Cout, K, stride, Lout;
};

// With colY = xr W (xr [P, Cin], W [Cin, CoutK], P = N L) and y = col2im(colY): gcol = im2col(g),
// dxr = gcol W^T, dW += xr^T gcol, db += sums of g over n and positions.
template <class T>
void conv_transpose1d_backward(Tape<T>& t, Node<T>& node) {
  const auto& s = Tape<T>::template saved<ConvTranspose1dState<T>>(node);
  const int64_t P = s.N * s.L, OK = s.Cout * s.K;
  const T* g = node.grad;
  T* gcol = t.template alloc<T>(P * OK);
  GXL_PARALLEL_FOR(P * OK)
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t l = 0; l < s.L; ++l)
      for (int64_t o = 0; o < s.Cout; ++o)
        for (int64_t k = 0; k < s.K; ++k)
          gcol[(n * s.L + l) * OK + o * s.K + k] = g[(n * s.Cout + o) * s.Lout + l * s.stride + k];
  Node<T>& X = t.node(node.in[0]);
  Node<T>& W = t.node(node.in[1]);
  if (W.requires_grad) gemm<T>(true, false, s.Cin, OK, P, 1, s.xr, s.Cin, gcol, OK, 1, t.grad_of(node.in[1]), OK);
  if (node.n_in > 2 && t.node(node.in[2]).requires_grad) {
    T* gb = t.grad_of(node.in[2]);
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t o = 0; o < s.Cout; ++o)
        for (int64_t l = 0; l < s.Lout; ++l) gb[o] += g[(n * s.Cout + o) * s.Lout + l];
  }
  if (X.requires_grad) {
    T* dxr = t.template alloc<T>(P * s.Cin);
    gemm<T>(false, true, P, s.Cin, OK, 1, gcol, OK, W.val, OK, 0, dxr, s.Cin);
    T* gx = t.grad_of(node.in[0]);
    GXL_PARALLEL_FOR(P * s.Cin)
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t c = 0; c < s.Cin; ++c)
        for (int64_t l = 0; l < s.L; ++l) gx[(n * s.Cin + c) * s.L + l] += dxr[(n * s.L + l) * s.Cin + c];
  }
}
}  // namespace

template <class T>
Var<T> conv_transpose1d(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int stride) {
  const Shape &sx = x.shape(), &sw = weight.shape();
  GXL_CHECK(sx.nd == 3 && sw.nd == 3 && sx[1] == sw[0], "conv_transpose1d: input ", sx.str(), " and weight ", sw.str(),
            " must be [N, Cin, L] and [Cin, Cout, K]");
  GXL_CHECK(stride >= 1 && sx[2] >= 1, "conv_transpose1d: empty input ", sx.str(), " or stride ", stride, " < 1");
  const int64_t N = sx[0], Cin = sx[1], L = sx[2], Cout = sw[1], K = sw[2], Lout = (L - 1) * stride + K;
  if (bias.valid())
    GXL_CHECK(bias.shape().nd == 1 && bias.shape()[0] == Cout, "conv_transpose1d: bias ", bias.shape().str(),
              " does not match Cout ", Cout);
  Tape<T>& tape = *x.tape;
  const Shape out{N, Cout, Lout};
  Var<T> r = bias.valid() ? tape.make("conv_transpose1d", out, {x, weight, bias}, conv_transpose1d_backward<T>)
                          : tape.make("conv_transpose1d", out, {x, weight}, conv_transpose1d_backward<T>);
  const int64_t P = N * L, OK = Cout * K;
  auto& st = tape.template save<ConvTranspose1dState<T>>(r);
  st = {tape.template alloc<T>(P * Cin), N, Cin, L, Cout, K, stride, Lout};
  const T* xv = x.data();
  GXL_PARALLEL_FOR(P * Cin)
  for (int64_t n = 0; n < N; ++n)
    for (int64_t c = 0; c < Cin; ++c)
      for (int64_t l = 0; l < L; ++l) st.xr[(n * L + l) * Cin + c] = xv[(n * Cin + c) * L + l];
  T* col = tape.template alloc<T>(P * OK);
  gemm<T>(false, false, P, OK, Cin, 1, st.xr, Cin, weight.data(), OK, 0, col, OK);  // [P, CoutK]
  T* y = r.data();
  const T* b = bias.valid() ? bias.data() : nullptr;
  // col2im: overlapping positions add; each (n, o) row is independent
  GXL_PARALLEL_FOR(N * Cout * Lout)
  for (int64_t n = 0; n < N; ++n)
    for (int64_t o = 0; o < Cout; ++o) {
      T* yr = y + (n * Cout + o) * Lout;
      for (int64_t i = 0; i < Lout; ++i) yr[i] = b ? b[o] : T(0);
      for (int64_t l = 0; l < L; ++l) {
        const T* c = col + (n * L + l) * OK + o * K;
        for (int64_t k = 0; k < K; ++k) yr[l * stride + k] += c[k];
      }
    }
  return r;
}

template Var<float> conv_transpose1d(const Var<float>&, const Var<float>&, const Var<float>&, int);
template Var<double> conv_transpose1d(const Var<double>&, const Var<double>&, const Var<double>&, int);

}  // namespace gxl
