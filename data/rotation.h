// Rotations for BVH motion: Euler angles (degrees, any of the six Tait-Bryan orders) <-> 3x3
// matrix <-> 6D (first two columns) <-> unit quaternion.
// Contract (docs/specs.md §2, docs/model-spec.md §6): column vectors, child-to-parent, channels C1 C2 C3 with
// angles a1 a2 a3 give M = R_C1(a1) * R_C2(a2) * R_C3(a3) (intrinsic order). 6D of M is
// [M00, M10, M20, M01, M11, M21]; back via Gram-Schmidt, so any 6 numbers map to a rotation.
#pragma once
#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace gxl {

using Mat3 = Eigen::Matrix3d;
using Vec3 = std::array<double, 3>;

// Axis indices of the three channels in file order, X=0 Y=1 Z=2 (a permutation of {0,1,2}).
struct EulerOrder {
  std::array<int, 3> axis{2, 0, 1};  // default ZXY, the GENEA order
  bool operator==(const EulerOrder&) const = default;
  std::string str() const;  // "ZXY"
};

// "ZXY", "xyz", ...; throws gxl::Error naming the text if it is not a permutation of XYZ.
EulerOrder parse_euler_order(const std::string& text);

// Right-handed elementary rotation about axis (0,1,2) by `deg` degrees.
Mat3 axis_rotation(int axis, double deg);

// M = R_axis0(a0) R_axis1(a1) R_axis2(a2); angles in degrees, in channel order.
Mat3 euler_to_matrix(const Vec3& deg, const EulerOrder& order);

// Inverse of euler_to_matrix for a rotation matrix: middle angle in [-90, 90], others in
// (-180, 180]. At gimbal lock (middle angle +-90) the last angle is set to 0 and the first takes
// the whole remaining rotation; the matrix is reproduced, the angles need not be.
Vec3 matrix_to_euler(const Mat3& m, const EulerOrder& order);

// [M00, M10, M20, M01, M11, M21].
std::array<double, 6> matrix_to_6d(const Mat3& m);

// Gram-Schmidt: b1 = N(a1), b2 = N(a2 - (b1.a2) b1), b3 = b1 x b2, columns [b1 b2 b3].
// Degenerate inputs (|a1| ~ 0, a2 parallel to a1) fall back to a deterministic orthonormal
// completion instead of producing NaN, so any network output decodes to a valid rotation.
template <class S>
Mat3 sixd_to_matrix(const S* d6);

// Convenience for whole frames: Euler channels of one joint straight to 6D and back.
std::array<double, 6> euler_to_6d(const Vec3& deg, const EulerOrder& order);

}  // namespace gxl
