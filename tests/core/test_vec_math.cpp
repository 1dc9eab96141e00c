#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/vec_math.h"

TEST_CASE("vec::exp_nonpos matches std::exp to a few ulp on [-87, 0]", "[vec_math]") {
  double worst = 0;
  for (int k0 = 0; k0 <= 870000; k0 += 16) {
    gxl::vec::f16 x;
    for (int l = 0; l < 16; ++l) x[l] = -float(std::min(k0 + l, 870000)) * 1e-4f;
    const gxl::vec::f16 y = gxl::vec::exp_nonpos(x);
    for (int l = 0; l < 16; ++l) {
      const double ref = std::exp(double(x[l]));
      worst = std::max(worst, std::abs(double(y[l]) - ref) / ref);
    }
  }
  CHECK(worst < 3e-7);  // float epsilon is 1.19e-7
  CHECK(gxl::vec::exp_nonpos(gxl::vec::f16{})[0] == 1.0f);
}

TEST_CASE("vec::exp_nonpos clamps below -87 to a tiny normal float", "[vec_math]") {
  gxl::vec::f16 x{};
  x[0] = -87.0f;
  x[1] = -1000.0f;
  x[2] = -std::numeric_limits<float>::infinity();
  const gxl::vec::f16 y = gxl::vec::exp_nonpos(x);
  CHECK(std::isnormal(y[0]));
  CHECK(y[1] == y[0]);
  CHECK(y[2] == y[0]);
}

TEST_CASE("exp_shift_sum matches std::exp for every tail length, and leaves x[n..] alone", "[vec_math]") {
  for (int64_t n = 0; n <= 50; ++n) {
    std::vector<float> x(size_t(n) + 3);
    for (int64_t j = 0; j < n + 3; ++j) x[size_t(j)] = 0.5f - 0.37f * float(j % 11) - 0.01f * float(j);
    const std::vector<float> before = x;
    const float m = 0.5f;  // the row max (x[0]), as in a softmax
    double zref = 0;
    for (int64_t j = 0; j < n; ++j) zref += std::exp(double(before[size_t(j)]) - double(m));
    const float z = gxl::exp_shift_sum(x.data(), n, m);
    for (int64_t j = 0; j < n; ++j) {
      const double ref = std::exp(double(before[size_t(j)]) - double(m));
      REQUIRE(std::abs(double(x[size_t(j)]) - ref) <= 3e-7 * ref);
    }
    for (int64_t j = n; j < n + 3; ++j) REQUIRE(x[size_t(j)] == before[size_t(j)]);
    CHECK(std::abs(double(z) - zref) <= 1e-6 * (1 + zref));
  }
  std::vector<double> xd{-1.0, -2.0, 0.0};
  const double zd = gxl::exp_shift_sum(xd.data(), 3, 0.0);
  CHECK(xd[1] == std::exp(-2.0));
  CHECK(zd == std::exp(-1.0) + std::exp(-2.0) + 1.0);
}
