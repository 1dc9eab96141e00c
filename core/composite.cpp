#include "core/composite.h"

#include <cmath>
#include <limits>

namespace gxl::composite {

template <class T>
Var<T> softmax(const Var<T>& x, const Var<T>* mask) {
  Var<T> z = mask ? add(x, *mask) : x;
  const Shape& s = z.shape();
  const int64_t R = s.rows(), L = s.back();
  Shape ms = s;
  ms.d[ms.nd - 1] = 1;
  Var<T> mx = z.tape->zeros(ms);
  for (int64_t r = 0; r < R; ++r) {
    T m = -std::numeric_limits<T>::infinity();
    for (int64_t j = 0; j < L; ++j) m = std::max(m, z.data()[r * L + j]);
    mx.data()[r] = std::isfinite(m) ? m : T(0);
  }
  Var<T> e = exp(sub(z, mx));
  return div(e, sum(e, {-1}, true));
}

template <class T>
Var<T> layer_norm(const Var<T>& x, const Var<T>& gamma, const Var<T>& beta, double eps) {
  Var<T> c = sub(x, mean(x, {-1}, true));
  Var<T> var = mean(square(c), {-1}, true);
  return add(mul(div(c, sqrt(add_scalar(var, eps))), gamma), beta);
}

template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& weight, const Var<T>& bias) {
  Var<T> y = matmul(x, weight, false, true);
  return bias.valid() ? add(y, bias) : y;
}

template <class T>
Var<T> dropout(const Var<T>& x, double p, Rng& rng, bool training) {
  if (!training || p == 0.0) return x;
  Var<T> m = x.tape->zeros(x.shape());
  for (int64_t i = 0; i < x.numel(); ++i) m.data()[i] = dropout_keep(rng, uint64_t(i), p) ? T(1.0 / (1.0 - p)) : T(0);
  rng.skip(uint64_t(x.numel()));
  return mul(x, m);
}

#define GXL_INSTANTIATE(T)                                                         \
  template Var<T> softmax(const Var<T>&, const Var<T>*);                           \
  template Var<T> layer_norm(const Var<T>&, const Var<T>&, const Var<T>&, double); \
  template Var<T> linear(const Var<T>&, const Var<T>&, const Var<T>&);             \
  template Var<T> dropout(const Var<T>&, double, Rng&, bool);
GXL_INSTANTIATE(float)
GXL_INSTANTIATE(double)

}  // namespace gxl::composite
