// Must NOT compile: an elementwise op with a backward but no forward (tests/CMakeLists.txt, WILL_FAIL).
#include "core/elementwise.h"

namespace gxl {
struct CubeOp {
  static constexpr const char* name = "cube";
  template <class T>
  static T backward(T x, T y, T g) {  // d x^3 = 3x^2
    return T(3) * x * x * g;
  }
};
GXL_ELEMENTWISE(CubeOp, cube)  // fails here, where the op is defined, even if cube() is never called
}  // namespace gxl
