#include "data/rotation.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"

namespace gxl {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// +1 for the cyclic orders XYZ, YZX, ZXY; -1 for XZY, YXZ, ZYX.
int parity(const EulerOrder& o) { return ((o.axis[1] - o.axis[0] + 3) % 3 == 1) ? 1 : -1; }
}  // namespace

std::string EulerOrder::str() const {
  std::string s;
  for (int a : axis) s += char('X' + a);
  return s;
}

EulerOrder parse_euler_order(const std::string& text) {
  GXL_CHECK(text.size() == 3, "euler order '", text, "': expected three letters from X, Y, Z");
  EulerOrder o;
  int seen = 0;
  for (int i = 0; i < 3; ++i) {
    char c = char(std::toupper(static_cast<unsigned char>(text[i])));
    GXL_CHECK(c >= 'X' && c <= 'Z', "euler order '", text, "': '", text[i], "' is not X, Y or Z");
    o.axis[i] = c - 'X';
    GXL_CHECK(!(seen & (1 << o.axis[i])), "euler order '", text, "': axis ", c, " repeated");
    seen |= 1 << o.axis[i];
  }
  return o;
}

Mat3 axis_rotation(int axis, double deg) {
  const double c = std::cos(deg * kDeg), s = std::sin(deg * kDeg);
  Mat3 r = Mat3::Identity();
  const int j = (axis + 1) % 3, k = (axis + 2) % 3;  // (axis, j, k) cyclic
  r(j, j) = c;
  r(j, k) = -s;
  r(k, j) = s;
  r(k, k) = c;
  return r;
}

Mat3 euler_to_matrix(const Vec3& deg, const EulerOrder& o) {
  return axis_rotation(o.axis[0], deg[0]) * axis_rotation(o.axis[1], deg[1]) * axis_rotation(o.axis[2], deg[2]);
}

Vec3 matrix_to_euler(const Mat3& m, const EulerOrder& o) {
  const int i = o.axis[0], j = o.axis[1], k = o.axis[2];
  const double s = parity(o);
  // cos(b) from two entries of row i, so b stays accurate near +-90 where asin is ill-conditioned.
  const double cb = std::hypot(m(i, i), m(i, j));
  const double b = std::atan2(s * m(i, k), cb);
  double a, c;
  if (cb < 1e-12) {
    c = 0.0;
    a = std::atan2(s * m(k, j), m(j, j));
  } else {
    a = std::atan2(-s * m(j, k), m(k, k));
    // Undo R_i(a) and read c from row j of R_j(b) R_k(c): [.., cos c, ..] with s*sin c at column i.
    const double ca = std::cos(a), sa = std::sin(a);
    const double nji = ca * m(j, i) + s * sa * m(k, i);
    const double njj = ca * m(j, j) + s * sa * m(k, j);
    c = std::atan2(s * nji, njj);
  }
  return {a / kDeg, b / kDeg, c / kDeg};
}

std::array<double, 6> matrix_to_6d(const Mat3& m) { return {m(0, 0), m(1, 0), m(2, 0), m(0, 1), m(1, 1), m(2, 1)}; }

template <class S>
Mat3 sixd_to_matrix(const S* d6) {
  const Eigen::Vector3d a1{double(d6[0]), double(d6[1]), double(d6[2])};
  const Eigen::Vector3d a2{double(d6[3]), double(d6[4]), double(d6[5])};
  constexpr double kTiny = 1e-12;
  double n1 = a1.norm();
  Eigen::Vector3d b1 = n1 > kTiny ? Eigen::Vector3d(a1 / n1) : Eigen::Vector3d::UnitX();
  Eigen::Vector3d r = a2 - b1.dot(a2) * b1;
  double n2 = r.norm();
  if (n2 <= kTiny) {
    // a2 carries no direction off b1: complete with the unit axis least aligned with b1.
    Eigen::Index axis;
    b1.cwiseAbs().minCoeff(&axis);
    Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
    r = e - b1.dot(e) * b1;
    n2 = r.norm();
  }
  Eigen::Vector3d b2 = r / n2;
  Mat3 m;
  m.col(0) = b1;
  m.col(1) = b2;
  m.col(2) = b1.cross(b2);
  return m;
}

template Mat3 sixd_to_matrix<float>(const float*);
template Mat3 sixd_to_matrix<double>(const double*);

std::array<double, 6> euler_to_6d(const Vec3& deg, const EulerOrder& order) {
  return matrix_to_6d(euler_to_matrix(deg, order));
}

}  // namespace gxl
