// add, sub, mul, div with numpy broadcasting, and scalar variants.
#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
enum BinOp : int64_t { kAdd, kSub, kMul, kDiv };
const char* kBinName[] = {"add", "sub", "mul", "div"};

struct BinaryState {
  int64_t op;  // a BinOp
};
// out = a * s + c: backward needs s only.
struct AffineScalarState {
  double s;
};

template <class T>
inline T apply(int64_t op, T a, T b) {
  switch (op) {
    case kAdd:
      return a + b;
    case kSub:
      return a - b;
    case kMul:
      return a * b;
    default:
      return a / b;
  }
}

// Backward of out = a (op) b. For broadcast inputs several output elements map to one input element,
// so the accumulation runs serially over the broadcast walk; equal shapes take a parallel flat loop.
//   add: ga += g, gb += g     sub: ga += g, gb -= g
//   mul: ga += g b, gb += g a div: ga += g / b, gb -= g a / b^2
template <class T>
void binary_backward(Tape<T>& t, Node<T>& n) {
  const int64_t op = Tape<T>::template saved<BinaryState>(n).op;
  Node<T>& A = t.node(n.in[0]);
  Node<T>& B = t.node(n.in[1]);
  const T *a = A.val, *b = B.val, *g = n.grad;
  T* ga = A.requires_grad ? t.grad_of(n.in[0]) : nullptr;
  T* gb = B.requires_grad ? t.grad_of(n.in[1]) : nullptr;
  const int64_t N = n.shape.numel();
  auto dA = [op](T g, T av, T bv) { return op == kMul ? g * bv : op == kDiv ? g / bv : g; };
  auto dB = [op](T g, T av, T bv) {
    return op == kAdd ? g : op == kSub ? -g : op == kMul ? g * av : -g * av / (bv * bv);
  };
  if (A.shape == n.shape && B.shape == n.shape) {
    GXL_PARALLEL_FOR(N)
    for (int64_t i = 0; i < N; ++i) {
      if (ga) ga[i] += dA(g[i], a[i], b[i]);
      if (gb) gb[i] += dB(g[i], a[i], b[i]);
    }
    return;
  }
  int64_t sa[kMaxDims], sb[kMaxDims];
  broadcast_strides(A.shape, n.shape, sa);
  broadcast_strides(B.shape, n.shape, sb);
  for_each_index(n.shape, sa, sb, [&](int64_t o, int64_t ia, int64_t ib) {
    if (ga) ga[ia] += dA(g[o], a[ia], b[ib]);
    if (gb) gb[ib] += dB(g[o], a[ia], b[ib]);
  });
}

template <class T>
Var<T> binary(int64_t op, const Var<T>& x, const Var<T>& y) {
  GXL_CHECK(x.tape == y.tape, kBinName[op], ": operands live on different tapes");
  const Shape out = broadcast_shapes(kBinName[op], x.shape(), y.shape());
  Var<T> r = x.tape->make(kBinName[op], out, {x, y}, binary_backward<T>);
  r.tape->template save<BinaryState>(r).op = op;
  const T *a = x.data(), *b = y.data();
  T* o = r.data();
  const int64_t N = out.numel();
  if (x.shape() == out && y.shape() == out) {
    GXL_PARALLEL_FOR(N)
    for (int64_t i = 0; i < N; ++i) o[i] = apply(op, a[i], b[i]);
  } else if (x.shape() == out && y.numel() == 1) {
    const T bv = b[0];
    GXL_PARALLEL_FOR(N)
    for (int64_t i = 0; i < N; ++i) o[i] = apply(op, a[i], bv);
  } else {
    int64_t sa[kMaxDims], sb[kMaxDims];
    broadcast_strides(x.shape(), out, sa);
    broadcast_strides(y.shape(), out, sb);
    for_each_index(out, sa, sb, [&](int64_t oi, int64_t ia, int64_t ib) { o[oi] = apply(op, a[ia], b[ib]); });
  }
  return r;
}

// out = a * s + c: backward ga += g * s.
template <class T>
void affine_scalar_backward(Tape<T>& t, Node<T>& n) {
  T* ga = t.grad_of(n.in[0]);
  const T s = T(Tape<T>::template saved<AffineScalarState>(n).s);
  const int64_t N = n.shape.numel();
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) ga[i] += n.grad[i] * s;
}

template <class T>
Var<T> affine_scalar(const char* name, const Var<T>& x, double s, double c) {
  Var<T> r = x.tape->make(name, x.shape(), {x}, affine_scalar_backward<T>);
  r.tape->template save<AffineScalarState>(r).s = s;
  const T* a = x.data();
  T* o = r.data();
  const T ts = T(s), tc = T(c);
  const int64_t N = x.numel();
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) o[i] = a[i] * ts + tc;
  return r;
}
}  // namespace

template <class T>
Var<T> add(const Var<T>& a, const Var<T>& b) {
  return binary<T>(kAdd, a, b);
}
template <class T>
Var<T> sub(const Var<T>& a, const Var<T>& b) {
  return binary<T>(kSub, a, b);
}
template <class T>
Var<T> mul(const Var<T>& a, const Var<T>& b) {
  return binary<T>(kMul, a, b);
}
template <class T>
Var<T> div(const Var<T>& a, const Var<T>& b) {
  return binary<T>(kDiv, a, b);
}
template <class T>
Var<T> add_scalar(const Var<T>& a, double s) {
  return affine_scalar<T>("add_scalar", a, 1.0, s);
}
template <class T>
Var<T> mul_scalar(const Var<T>& a, double s) {
  return affine_scalar<T>("mul_scalar", a, s, 0.0);
}

#define GXL_INSTANTIATE(T)                           \
  template Var<T> add(const Var<T>&, const Var<T>&); \
  template Var<T> sub(const Var<T>&, const Var<T>&); \
  template Var<T> mul(const Var<T>&, const Var<T>&); \
  template Var<T> div(const Var<T>&, const Var<T>&); \
  template Var<T> add_scalar(const Var<T>&, double); \
  template Var<T> mul_scalar(const Var<T>&, double);
GXL_INSTANTIATE(float)
GXL_INSTANTIATE(double)

}  // namespace gxl
