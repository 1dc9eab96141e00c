// Shape: the dimensions of a dense row-major tensor, up to kMaxDims axes, stored inline (no heap).
#pragma once
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "core/error.h"

namespace gxl {

constexpr int kMaxDims = 6;

struct Shape {
  int nd = 0;
  int64_t d[kMaxDims] = {};

  Shape() = default;
  Shape(std::initializer_list<int64_t> dims);
  explicit Shape(const std::vector<int64_t>& dims);

  int64_t operator[](int i) const { return d[i]; }
  int64_t& operator[](int i) { return d[i]; }
  int64_t numel() const;
  int64_t back() const { return nd ? d[nd - 1] : 1; }
  // Product of all axes but the last: the number of rows a last-axis kernel sees.
  int64_t rows() const { return nd ? numel() / d[nd - 1] : 1; }
  std::vector<int64_t> vec() const { return std::vector<int64_t>(d, d + nd); }
  std::string str() const;  // "[2, 3, 4]"
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }
};

// Resolves a possibly negative axis against nd; throws naming the op if out of range.
int resolve_axis(const char* op, int axis, int nd);

// Numpy broadcasting of two shapes; throws naming the op and both shapes.
Shape broadcast_shapes(const char* op, const Shape& a, const Shape& b);

// Element strides of `s` aligned right against an `out_nd`-axis shape; 0 where `s` is broadcast.
void broadcast_strides(const Shape& s, const Shape& out, int64_t* strides);

// Contiguous row-major strides.
void contiguous_strides(const Shape& s, int64_t* strides);

// Walks every index of `shape` in row-major order and calls f(out_offset, a_offset, b_offset), where
// a and b advance by their own strides (0 for broadcast axes). Innermost axis is a tight loop.
template <class F>
void for_each_index(const Shape& shape, const int64_t* sa, const int64_t* sb, F&& f) {
  const int nd = shape.nd;
  if (shape.numel() == 0) return;
  if (nd == 0) {
    f(0, 0, 0);
    return;
  }
  int64_t idx[kMaxDims] = {};
  int64_t ao = 0, bo = 0, oo = 0;
  const int64_t n_inner = shape.d[nd - 1], ia = sa[nd - 1], ib = sb[nd - 1];
  while (true) {
    for (int64_t k = 0; k < n_inner; ++k) f(oo + k, ao + k * ia, bo + k * ib);
    oo += n_inner;
    int ax = nd - 2;
    for (; ax >= 0; --ax) {
      ao += sa[ax];
      bo += sb[ax];
      if (++idx[ax] < shape.d[ax]) break;
      ao -= sa[ax] * shape.d[ax];
      bo -= sb[ax] * shape.d[ax];
      idx[ax] = 0;
    }
    if (ax < 0) return;
  }
}

}  // namespace gxl
