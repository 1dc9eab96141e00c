// Unary elementwise ops. Backward uses the saved input or output, whichever is cheaper.
#include <cmath>

#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
enum UnOp : int64_t { kRelu, kExp, kLog, kSqrt, kAbs, kSquare };
const char* kUnName[] = {"relu", "exp", "log", "sqrt", "abs", "square"};

template <class T>
void unary_backward(Tape<T>& t, Node<T>& n) {
  const T* x = t.node(n.in[0]).val;
  const T* y = n.val;
  const T* g = n.grad;
  T* gx = t.grad_of(n.in[0]);
  const int64_t N = n.shape.numel();
  switch (n.iarg[0]) {
    case kRelu:  // d relu = [x > 0]
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += x[i] > T(0) ? g[i] : T(0);
      break;
    case kExp:  // d e^x = e^x = y
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += g[i] * y[i];
      break;
    case kLog:  // d log x = 1/x
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += g[i] / x[i];
      break;
    case kSqrt:  // d sqrt x = 1 / (2 sqrt x) = 1 / (2y)
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += g[i] / (T(2) * y[i]);
      break;
    case kAbs:  // d |x| = sign(x), 0 at 0
      GXL_PARALLEL_FOR(N)
      for (int64_t i = 0; i < N; ++i) gx[i] += x[i] > T(0) ? g[i] : x[i] < T(0) ? -g[i] : T(0);
      break;
    default:  // d x^2 = 2x
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += T(2) * x[i] * g[i];
  }
}

template <class T>
Var<T> unary(int64_t op, const Var<T>& x) {
  Var<T> r = x.tape->make(kUnName[op], x.shape(), {x}, unary_backward<T>);
  r.tape->node(r).iarg[0] = op;
  const T* a = x.data();
  T* o = r.data();
  const int64_t N = x.numel();
  switch (op) {
    case kRelu:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = a[i] > T(0) ? a[i] : T(0);
      break;
    case kExp:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = std::exp(a[i]);
      break;
    case kLog:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = std::log(a[i]);
      break;
    case kSqrt:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = std::sqrt(a[i]);
      break;
    case kAbs:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = std::abs(a[i]);
      break;
    default:
      GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = a[i] * a[i];
  }
  return r;
}
}  // namespace

template <class T>
Var<T> relu(const Var<T>& x) {
  return unary<T>(kRelu, x);
}
template <class T>
Var<T> exp(const Var<T>& x) {
  return unary<T>(kExp, x);
}
template <class T>
Var<T> log(const Var<T>& x) {
  return unary<T>(kLog, x);
}
template <class T>
Var<T> sqrt(const Var<T>& x) {
  return unary<T>(kSqrt, x);
}
template <class T>
Var<T> abs(const Var<T>& x) {
  return unary<T>(kAbs, x);
}
template <class T>
Var<T> square(const Var<T>& x) {
  return unary<T>(kSquare, x);
}

#define GXL_INSTANTIATE(T)             \
  template Var<T> relu(const Var<T>&); \
  template Var<T> exp(const Var<T>&);  \
  template Var<T> log(const Var<T>&);  \
  template Var<T> sqrt(const Var<T>&); \
  template Var<T> abs(const Var<T>&);  \
  template Var<T> square(const Var<T>&);
GXL_INSTANTIATE(float)
GXL_INSTANTIATE(double)

}  // namespace gxl
