#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "core/error.h"
#include "data/rotation.h"

using namespace gxl;

namespace {
const char* kOrders[] = {"XYZ", "YZX", "ZXY", "XZY", "YXZ", "ZYX"};

double max_abs_diff(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff(); }

// Independent construction through Eigen's angle-axis, intrinsic C1 then C2 then C3.
Mat3 eigen_euler(const Vec3& deg, const EulerOrder& o) {
  const double k = M_PI / 180;
  Mat3 m = Mat3::Identity();
  for (int i = 0; i < 3; ++i)
    m = m * Eigen::AngleAxisd(deg[i] * k, Eigen::Vector3d::Unit(o.axis[i])).toRotationMatrix();
  return m;
}
}  // namespace

TEST_CASE("rotation: elementary matrices are right-handed", "[rotation]") {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  CHECK((axis_rotation(2, 90) * x - y).norm() < 1e-12);  // Rz: x -> y
  CHECK((axis_rotation(0, 90) * y - z).norm() < 1e-12);  // Rx: y -> z
  CHECK((axis_rotation(1, 90) * z - x).norm() < 1e-12);  // Ry: z -> x
}

TEST_CASE("rotation: euler -> matrix matches an independent construction, all orders", "[rotation]") {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ang(-180, 180);
  for (const char* name : kOrders) {
    const EulerOrder o = parse_euler_order(name);
    CHECK(o.str() == name);
    for (int i = 0; i < 200; ++i) {
      Vec3 e{ang(rng), ang(rng), ang(rng)};
      CHECK(max_abs_diff(euler_to_matrix(e, o), eigen_euler(e, o)) < 1e-12);
    }
  }
}

TEST_CASE("rotation: matrix -> euler round trip for random rotations in every order", "[rotation]") {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> ang(-179.9, 179.9), mid(-89.5, 89.5);
  for (const char* name : kOrders) {
    INFO("order " << name);
    const EulerOrder o = parse_euler_order(name);
    double worst_m = 0, worst_a = 0;
    for (int i = 0; i < 2000; ++i) {
      const Vec3 e{ang(rng), mid(rng), ang(rng)};
      const Mat3 m = euler_to_matrix(e, o);
      const Vec3 back = matrix_to_euler(m, o);
      worst_m = std::max(worst_m, max_abs_diff(euler_to_matrix(back, o), m));
      for (int k = 0; k < 3; ++k) worst_a = std::max(worst_a, std::fabs(back[k] - e[k]));
    }
    CHECK(worst_m < 1e-12);
    CHECK(worst_a < 1e-8);  // unique angles away from gimbal lock
  }
}

TEST_CASE("rotation: decomposition agrees with the specs.md table for ZXY", "[rotation]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ang(-170, 170), mid(-80, 80);
  const EulerOrder o = parse_euler_order("ZXY");
  for (int i = 0; i < 100; ++i) {
    const Mat3 m = euler_to_matrix({ang(rng), mid(rng), ang(rng)}, o);
    const Vec3 e = matrix_to_euler(m, o);
    const double d = 180 / M_PI;
    CHECK(e[1] == Approx(std::asin(m(2, 1)) * d).margin(1e-9));
    CHECK(e[0] == Approx(std::atan2(-m(0, 1), m(1, 1)) * d).margin(1e-9));
    CHECK(e[2] == Approx(std::atan2(-m(2, 0), m(2, 2)) * d).margin(1e-9));
  }
}

TEST_CASE("rotation: gimbal lock reproduces the matrix in every order", "[rotation]") {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> ang(-180, 180);
  for (const char* name : kOrders) {
    INFO("order " << name);
    const EulerOrder o = parse_euler_order(name);
    for (double b : {90.0, -90.0, 90.0 - 1e-7, -90.0 + 1e-9, 89.9999}) {
      for (int i = 0; i < 50; ++i) {
        const Mat3 m = euler_to_matrix({ang(rng), b, ang(rng)}, o);
        const Vec3 back = matrix_to_euler(m, o);
        CHECK(std::isfinite(back[0]));
        CHECK(std::isfinite(back[2]));
        CHECK(max_abs_diff(euler_to_matrix(back, o), m) < 1e-9);
      }
    }
    // Exactly locked: the last angle is zeroed by convention.
    const Vec3 locked = matrix_to_euler(euler_to_matrix({30, 90, 40}, o), o);
    CHECK(locked[2] == 0.0);
    CHECK(std::fabs(std::fabs(locked[1]) - 90) < 1e-6);
  }
}

TEST_CASE("rotation: 6D is the first two columns and Gram-Schmidt inverts it", "[rotation]") {
  const Mat3 m = euler_to_matrix({10, 20, 30}, parse_euler_order("ZXY"));
  const auto d = matrix_to_6d(m);
  CHECK(d[0] == m(0, 0));
  CHECK(d[1] == m(1, 0));
  CHECK(d[2] == m(2, 0));
  CHECK(d[3] == m(0, 1));
  CHECK(d[4] == m(1, 1));
  CHECK(d[5] == m(2, 1));
  CHECK(max_abs_diff(sixd_to_matrix(d.data()), m) < 1e-14);
  const std::array<float, 6> f{float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4]), float(d[5])};
  CHECK(max_abs_diff(sixd_to_matrix(f.data()), m) < 1e-6);
}

TEST_CASE("rotation: Gram-Schmidt turns arbitrary 6 numbers into a rotation", "[rotation]") {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 500; ++i) {
    std::array<double, 6> d;
    for (auto& v : d) v = g(rng) * 3;
    const Mat3 r = sixd_to_matrix(d.data());
    CHECK(max_abs_diff(r.transpose() * r, Mat3::Identity()) < 1e-12);
    CHECK(r.determinant() == Approx(1.0).margin(1e-12));
    const Eigen::Vector3d a1(d[0], d[1], d[2]);
    CHECK((r.col(0) - a1.normalized()).norm() < 1e-12);
    // b2 lies in the plane of a1 and a2, on a2's side.
    const Eigen::Vector3d a2(d[3], d[4], d[5]);
    CHECK(r.col(1).dot(a2) >= -1e-12);
    CHECK(std::fabs(r.col(2).dot(a2)) < 1e-9);
  }
  // Degenerate inputs still give rotations, never NaN.
  const std::array<double, 6> zeros{0, 0, 0, 0, 0, 0}, parallel{1, 2, 3, 2, 4, 6}, a2zero{0, 0, 5, 0, 0, 0};
  for (const auto* d : {&zeros, &parallel, &a2zero}) {
    const Mat3 r = sixd_to_matrix(d->data());
    CHECK(r.allFinite());
    CHECK(max_abs_diff(r.transpose() * r, Mat3::Identity()) < 1e-12);
    CHECK(r.determinant() == Approx(1.0));
  }
}

TEST_CASE("rotation: bad Euler order names are errors", "[rotation]") {
  CHECK_THROWS_AS(parse_euler_order("XXY"), Error);
  CHECK_THROWS_AS(parse_euler_order("XY"), Error);
  CHECK_THROWS_WITH(parse_euler_order("ZXW"), Catch::Contains("ZXW"));
  CHECK(parse_euler_order("zxy") == parse_euler_order("ZXY"));
}
