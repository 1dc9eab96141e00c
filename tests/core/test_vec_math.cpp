#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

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
