#include "core/batch_norm.h"

#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace gxl {

namespace {
template <class T>
struct BatchNormState {
  T* xhat;  // [N, C, L]: normalised input
  T* istd;  // [C]: 1 / sqrt(var + eps)
  int64_t N, C, L;
  bool train;  // batch statistics (their gradient flows back through mu and var) or constants
};

// [N, C] is [N, C, 1].
void dims(const Shape& s, int64_t& N, int64_t& C, int64_t& L, const char* op) {
  GXL_CHECK(s.nd == 2 || s.nd == 3, op, ": input must be [N, C] or [N, C, L], got ", s.str());
  N = s[0];
  C = s[1];
  L = s.nd == 3 ? s[2] : 1;
}

// Per channel, M = N L, g = dy: dw += sum g xhat, db += sum g, and
//   train: dx += w istd / M (M g - sum g - xhat sum g xhat)   (mu and var depend on x)
//   eval:  dx += w istd g
template <class T>
void batch_norm_backward(Tape<T>& t, Node<T>& node) {
  const auto& s = Tape<T>::template saved<BatchNormState<T>>(node);
  const T* g = node.grad;
  const int64_t M = s.N * s.L;
  const bool dxw = t.node(node.in[0]).requires_grad;
  const T* w = t.node(node.in[1]).val;
  T* gw = t.node(node.in[1]).requires_grad ? t.grad_of(node.in[1]) : nullptr;
  T* gb = t.node(node.in[2]).requires_grad ? t.grad_of(node.in[2]) : nullptr;
  T* gx = dxw ? t.grad_of(node.in[0]) : nullptr;
  GXL_PARALLEL_FOR(M * s.C)
  for (int64_t c = 0; c < s.C; ++c) {
    double sg = 0, sgx = 0;
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t l = 0; l < s.L; ++l) {
        const int64_t i = (n * s.C + c) * s.L + l;
        sg += double(g[i]);
        sgx += double(g[i]) * double(s.xhat[i]);
      }
    if (gw) gw[c] += T(sgx);
    if (gb) gb[c] += T(sg);
    if (!gx) continue;
    const T k = w[c] * s.istd[c];
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t l = 0; l < s.L; ++l) {
        const int64_t i = (n * s.C + c) * s.L + l;
        gx[i] += s.train ? k * T((double(g[i]) * double(M) - sg - double(s.xhat[i]) * sgx) / double(M)) : k * g[i];
      }
  }
}

template <class T>
Var<T> batch_norm_node(const char* op, const Var<T>& x, const Var<T>& weight, const Var<T>& bias, bool train, T* mean,
                       T* var, double eps) {
  int64_t N, C, L;
  dims(x.shape(), N, C, L, op);
  GXL_CHECK(weight.valid() && bias.valid() && weight.shape().nd == 1 && weight.shape()[0] == C &&
                bias.shape().nd == 1 && bias.shape()[0] == C,
            op, ": weight and bias must be [", C, "] for input ", x.shape().str());
  Tape<T>& tape = *x.tape;
  Var<T> r = tape.make(op, x.shape(), {x, weight, bias}, batch_norm_backward<T>);
  auto& st = tape.template save<BatchNormState<T>>(r);
  st = {tape.template alloc<T>(N * C * L), tape.template alloc<T>(C), N, C, L, train};
  const T *xv = x.data(), *w = weight.data(), *b = bias.data();
  T* y = r.data();
  const int64_t M = N * L;
  GXL_PARALLEL_FOR(M * C)
  for (int64_t c = 0; c < C; ++c) {
    if (train) {  // two-pass mean and biased variance, accumulated in double
      double m = 0, v = 0;
      for (int64_t n = 0; n < N; ++n)
        for (int64_t l = 0; l < L; ++l) m += double(xv[(n * C + c) * L + l]);
      m /= double(M);
      for (int64_t n = 0; n < N; ++n)
        for (int64_t l = 0; l < L; ++l) {
          const double d = double(xv[(n * C + c) * L + l]) - m;
          v += d * d;
        }
      mean[c] = T(m);
      var[c] = T(v / double(M));
    }
    const T mu = mean[c];
    const T is = T(1.0 / std::sqrt(double(var[c]) + eps));
    st.istd[c] = is;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t l = 0; l < L; ++l) {
        const int64_t i = (n * C + c) * L + l;
        st.xhat[i] = (xv[i] - mu) * is;
        y[i] = st.xhat[i] * w[c] + b[c];
      }
  }
  return r;
}
}  // namespace

template <class T>
Var<T> batch_norm_train(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double eps, T* batch_mean,
                        T* batch_var) {
  GXL_CHECK(x.shape().nd >= 2 && x.shape()[0] * (x.shape().nd == 3 ? x.shape()[2] : 1) > 1,
            "batch_norm_train: needs more than one value per channel, got ", x.shape().str());
  return batch_norm_node("batch_norm_train", x, weight, bias, true, batch_mean, batch_var, eps);
}

template <class T>
Var<T> batch_norm_eval(const Var<T>& x, const T* running_mean, const T* running_var, const Var<T>& weight,
                       const Var<T>& bias, double eps) {
  return batch_norm_node("batch_norm_eval", x, weight, bias, false, const_cast<T*>(running_mean),
                         const_cast<T*>(running_var), eps);
}

template Var<float> batch_norm_train(const Var<float>&, const Var<float>&, const Var<float>&, double, float*, float*);
template Var<double> batch_norm_train(const Var<double>&, const Var<double>&, const Var<double>&, double, double*,
                                      double*);
template Var<float> batch_norm_eval(const Var<float>&, const float*, const float*, const Var<float>&, const Var<float>&,
                                    double);
template Var<double> batch_norm_eval(const Var<double>&, const double*, const double*, const Var<double>&,
                                     const Var<double>&, double);

}  // namespace gxl
