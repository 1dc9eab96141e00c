// Control for the compile-fail checks: a complete elementwise op, compiled with the same command, must build,
// so that the failing files fail because of what they leave out and not because of the command.
#include "core/elementwise.h"

namespace gxl {
struct CubeOp {
  static constexpr const char* name = "cube";
  template <class T>
  static T f(T x) {
    return x * x * x;
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d x^3 = 3x^2
    return T(3) * x * x * g;
  }
};
GXL_ELEMENTWISE(CubeOp, cube)

template Var<float> cube(const Var<float>&);
}  // namespace gxl
