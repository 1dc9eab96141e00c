#include "core/shape.h"

#include <sstream>

namespace gxl {

Shape::Shape(std::initializer_list<int64_t> dims) {
  GXL_CHECK((int)dims.size() <= kMaxDims, "Shape: at most ", kMaxDims, " axes, got ", dims.size());
  for (int64_t v : dims) {
    GXL_CHECK(v >= -1, "Shape: negative dimension ", v, " (only reshape takes -1)");
    d[nd++] = v;
  }
}

Shape::Shape(const std::vector<int64_t>& dims) {
  GXL_CHECK((int)dims.size() <= kMaxDims, "Shape: at most ", kMaxDims, " axes, got ", dims.size());
  for (int64_t v : dims) {
    GXL_CHECK(v >= -1, "Shape: negative dimension ", v, " (only reshape takes -1)");
    d[nd++] = v;
  }
}

int64_t Shape::numel() const {
  int64_t n = 1;
  for (int i = 0; i < nd; ++i) n *= d[i];
  return n;
}

std::string Shape::str() const {
  std::ostringstream os;
  os << "[";
  for (int i = 0; i < nd; ++i) os << (i ? ", " : "") << d[i];
  os << "]";
  return os.str();
}

bool Shape::operator==(const Shape& o) const {
  if (nd != o.nd) return false;
  for (int i = 0; i < nd; ++i)
    if (d[i] != o.d[i]) return false;
  return true;
}

int resolve_axis(const char* op, int axis, int nd) {
  int a = axis < 0 ? axis + nd : axis;
  GXL_CHECK(a >= 0 && a < nd, op, ": axis ", axis, " out of range for a ", nd, "-d tensor");
  return a;
}

Shape broadcast_shapes(const char* op, const Shape& a, const Shape& b) {
  Shape out;
  out.nd = std::max(a.nd, b.nd);
  for (int i = 0; i < out.nd; ++i) {
    int ia = a.nd - out.nd + i, ib = b.nd - out.nd + i;
    int64_t da = ia >= 0 ? a.d[ia] : 1, db = ib >= 0 ? b.d[ib] : 1;
    GXL_CHECK(da == db || da == 1 || db == 1, op, ": shapes ", a.str(), " and ", b.str(), " do not broadcast (axis ", i,
              ": ", da, " vs ", db, ")");
    out.d[i] = da == 1 ? db : da;
  }
  return out;
}

void broadcast_strides(const Shape& s, const Shape& out, int64_t* strides) {
  int64_t st = 1;
  for (int i = out.nd - 1; i >= 0; --i) {
    int is = s.nd - out.nd + i;
    int64_t ds = is >= 0 ? s.d[is] : 1;
    strides[i] = (ds == 1) ? 0 : st;
    st *= ds;
  }
}

void contiguous_strides(const Shape& s, int64_t* strides) {
  int64_t st = 1;
  for (int i = s.nd - 1; i >= 0; --i) {
    strides[i] = st;
    st *= s.d[i];
  }
}

}  // namespace gxl
