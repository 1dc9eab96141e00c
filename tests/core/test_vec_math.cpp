#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "core/vec_math.h"

TEST_CASE("exp_nonpos(float) matches std::exp to a few ulp on [-87, 0]", "[vec_math]") {
  double worst = 0;
  for (int k = 0; k <= 870000; ++k) {
    const float x = -float(k) * 1e-4f;
    const double ref = std::exp(double(x));
    const double rel = std::abs(double(gxl::exp_nonpos(x)) - ref) / ref;
    worst = rel > worst ? rel : worst;
  }
  CHECK(worst < 3e-7);  // float epsilon is 1.19e-7
  CHECK(gxl::exp_nonpos(0.0f) == 1.0f);
}

TEST_CASE("exp_nonpos clamps below -87 to a tiny normal float, and double is std::exp", "[vec_math]") {
  const float tiny = gxl::exp_nonpos(-87.0f);
  CHECK(std::isnormal(tiny));
  CHECK(gxl::exp_nonpos(-1000.0f) == tiny);
  CHECK(gxl::exp_nonpos(-std::numeric_limits<float>::infinity()) == tiny);
  CHECK(gxl::exp_nonpos(-1.25) == std::exp(-1.25));
}

TEST_CASE("exp_shift_sum matches element-wise exp_nonpos for every tail length, and leaves x[n..] alone", "[vec_math]") {
  for (int64_t n = 0; n <= 50; ++n) {
    std::vector<float> x(size_t(n) + 3), ref;
    for (int64_t j = 0; j < n + 3; ++j) x[size_t(j)] = 0.5f - 0.37f * float(j % 11) - 0.01f * float(j);
    ref = x;
    const float m = 0.5f;  // the row max (x[0]), as in a softmax
    double zref = 0;
    for (int64_t j = 0; j < n; ++j) {
      ref[size_t(j)] = gxl::exp_nonpos(ref[size_t(j)] - m);
      zref += ref[size_t(j)];
    }
    const float z = gxl::exp_shift_sum(x.data(), n, m);
    // vector and scalar code may contract the polynomial into FMAs differently: equal to an ulp or two
    for (int64_t j = 0; j < n; ++j) REQUIRE(std::abs(x[size_t(j)] - ref[size_t(j)]) <= 3e-7f * ref[size_t(j)]);
    for (int64_t j = n; j < n + 3; ++j) REQUIRE(x[size_t(j)] == ref[size_t(j)]);
    CHECK(std::abs(double(z) - zref) <= 1e-6 * (1 + zref));
  }
  std::vector<double> xd{-1.0, -2.0, 0.0};
  const double zd = gxl::exp_shift_sum(xd.data(), 3, 0.0);
  CHECK(xd[1] == std::exp(-2.0));
  CHECK(zd == std::exp(-1.0) + std::exp(-2.0) + 1.0);
}
