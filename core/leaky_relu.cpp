#include "core/leaky_relu.h"

#include "core/parallel.h"

namespace gxl {

namespace {
struct LeakyReluState {
  double slope;
};

// dx += g * (x > 0 ? 1 : slope)
template <class T>
void leaky_relu_backward(Tape<T>& t, Node<T>& node) {
  const T k = T(Tape<T>::template saved<LeakyReluState>(node).slope);
  const Node<T>& X = t.node(node.in[0]);
  if (!X.requires_grad) return;
  T* gx = t.grad_of(node.in[0]);
  const T *g = node.grad, *x = X.val;
  const int64_t N = node.shape.numel();
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) gx[i] += x[i] > T(0) ? g[i] : g[i] * k;
}
}  // namespace

template <class T>
Var<T> leaky_relu(const Var<T>& x, double slope) {
  Var<T> r = x.tape->make("leaky_relu", x.shape(), {x}, leaky_relu_backward<T>);
  x.tape->template save<LeakyReluState>(r).slope = slope;
  const T k = T(slope);
  const T* xv = x.data();
  T* y = r.data();
  const int64_t N = x.numel();
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) y[i] = xv[i] > T(0) ? xv[i] : xv[i] * k;
  return r;
}

template Var<float> leaky_relu(const Var<float>&, double);
template Var<double> leaky_relu(const Var<double>&, double);

}  // namespace gxl
