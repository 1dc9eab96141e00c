// Unary elementwise ops. Each op is ONE definition below: a struct with its name, its forward f and its
// backward (the input-gradient contribution from x, the saved output y and the output gradient g), plus a
// one-line GXL_ELEMENTWISE wrapper that makes the public function. One generic forward kernel and one
// generic backward kernel run every op, so an op cannot pair a forward with another op's backward.
//
// Contract of an op struct Op (checked by the UnaryOp concept, so a missing piece is a compile error):
//   static constexpr const char* name;                 // the node's op name
//   template <class T> static T f(T x);                // y = f(x)
//   template <class T> static T backward(T x, T y, T g);  // dL/dx = g f'(x), written from whichever of x, y
//                                                      // is cheaper
// Backward reads the input and output values of the node, so the op saves no state.
#pragma once
#include <cmath>
#include <concepts>
#include <cstdint>

#include "core/parallel.h"
#include "core/tape.h"

namespace gxl {

template <class Op, class T>
concept UnaryOp = requires(T x) {
  { Op::name } -> std::convertible_to<const char*>;
  { Op::template f<T>(x) } -> std::same_as<T>;
  { Op::template backward<T>(x, x, x) } -> std::same_as<T>;
};

// [N] -> [N]: gx += backward(x, y, g), accumulated as every backward does.
template <class Op, class T>
requires UnaryOp<Op, T>
void unary_backward(Tape<T>& t, Node<T>& n) {
  const T* x = t.node(n.in[0]).val;
  const T* y = n.val;
  const T* g = n.grad;
  T* gx = t.grad_of(n.in[0]);
  const int64_t N = n.shape.numel();
  GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) gx[i] += Op::backward(x[i], y[i], g[i]);
}

// [N] -> [N]: y = f(x), same shape.
template <class Op, class T>
requires UnaryOp<Op, T> Var<T> unary(const Var<T>& x) {
  Var<T> r = x.tape->make(Op::name, x.shape(), {x}, unary_backward<Op, T>);
  const T* a = x.data();
  T* o = r.data();
  const int64_t N = x.numel();
  GXL_PARALLEL_FOR(N) for (int64_t i = 0; i < N; ++i) o[i] = Op::f(a[i]);
  return r;
}

// The public function fn(x) of op struct Op; asserts the op is complete where it is defined.
#define GXL_ELEMENTWISE(Op, fn)                                                                      \
  static_assert(::gxl::UnaryOp<Op, float> && ::gxl::UnaryOp<Op, double>,                             \
                #Op ": an elementwise op needs name, template f(x) and template backward(x, y, g)"); \
  template <class T>                                                                                 \
  Var<T> fn(const Var<T>& x) {                                                                       \
    return ::gxl::unary<Op>(x);                                                                      \
  }

// ---- the ops ----

struct ReluOp {
  static constexpr const char* name = "relu";
  template <class T>
  static T f(T x) {
    return x > T(0) ? x : T(0);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d relu = [x > 0]
    return x > T(0) ? g : T(0);
  }
};
GXL_ELEMENTWISE(ReluOp, relu)

struct ExpOp {
  static constexpr const char* name = "exp";
  template <class T>
  static T f(T x) {
    return std::exp(x);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d e^x = e^x = y
    return g * y;
  }
};
GXL_ELEMENTWISE(ExpOp, exp)

struct LogOp {
  static constexpr const char* name = "log";
  template <class T>
  static T f(T x) {
    return std::log(x);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d log x = 1/x
    return g / x;
  }
};
GXL_ELEMENTWISE(LogOp, log)

struct SqrtOp {
  static constexpr const char* name = "sqrt";
  template <class T>
  static T f(T x) {
    return std::sqrt(x);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d sqrt x = 1 / (2 sqrt x) = 1 / (2y)
    return g / (T(2) * y);
  }
};
GXL_ELEMENTWISE(SqrtOp, sqrt)

struct AbsOp {  // subgradient 0 at 0
  static constexpr const char* name = "abs";
  template <class T>
  static T f(T x) {
    return std::abs(x);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d |x| = sign(x), 0 at 0
    return x > T(0) ? g : x < T(0) ? -g : T(0);
  }
};
GXL_ELEMENTWISE(AbsOp, abs)

struct SquareOp {
  static constexpr const char* name = "square";
  template <class T>
  static T f(T x) {
    return x * x;
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d x^2 = 2x
    return T(2) * x * g;
  }
};
GXL_ELEMENTWISE(SquareOp, square)

}  // namespace gxl
