// Must NOT compile: an elementwise op with a forward but no backward (tests/CMakeLists.txt, WILL_FAIL).
#include "core/elementwise.h"

namespace gxl {
struct CubeOp {
  static constexpr const char* name = "cube";
  template <class T>
  static T f(T x) {
    return x * x * x;
  }
};
GXL_ELEMENTWISE(CubeOp, cube)  // fails here, where the op is defined, even if cube() is never called
}  // namespace gxl
