// The GEMM against a double-precision product, on odd shapes and every transpose combination.
#include <catch2/catch.hpp>
#include <cmath>

#include "core/gemm.h"
#include "core/rng.h"

using namespace gxl;

TEST_CASE("gemm matches the double-precision reference") {
  struct Case {
    int64_t M, N, K;
  };
  std::vector<Case> cases = {{1, 1, 1}, {67, 45, 33}, {1, 64, 17}, {90, 130, 257}, {3, 1, 100}, {128, 128, 128}};
  Rng rng(3);
  INFO(startup_banner());
  for (auto c : cases)
    for (bool ta : {false, true})
      for (bool tb : {false, true})
        for (float beta : {0.f, 1.f, 0.5f}) {
          INFO("M " << c.M << " N " << c.N << " K " << c.K << " ta " << ta << " tb " << tb << " beta " << beta);
          const int64_t lda = (ta ? c.M : c.K) + 3, ldb = (tb ? c.K : c.N) + 1, ldc = c.N + 2;  // padded strides
          std::vector<float> A(size_t((ta ? c.K : c.M) * lda)), B(size_t((tb ? c.N : c.K) * ldb)), C(size_t(c.M * ldc));
          for (auto& v : A) v = float(rng.uniform(-1, 1));
          for (auto& v : B) v = float(rng.uniform(-1, 1));
          for (auto& v : C) v = float(rng.uniform(-1, 1));
          std::vector<float> R = C;
          gemm<float>(ta, tb, c.M, c.N, c.K, 0.75f, A.data(), lda, B.data(), ldb, beta, C.data(), ldc);
          gemm_reference<float>(ta, tb, c.M, c.N, c.K, 0.75f, A.data(), lda, B.data(), ldb, beta, R.data(), ldc);
          double worst = 0;
          for (int64_t i = 0; i < c.M; ++i)
            for (int64_t j = 0; j < c.N; ++j)
              worst = std::max(worst, double(std::abs(C[size_t(i * ldc + j)] - R[size_t(i * ldc + j)])));
          // float accumulation over K terms of size <= 1: error grows like sqrt(K) * 2^-24.
          CHECK(worst < 1e-5 * std::sqrt(double(c.K)) + 1e-6);
        }
}

TEST_CASE("gemm in double is exact to rounding") {
  Rng rng(4);
  const int64_t M = 31, N = 29, K = 47;
  std::vector<double> A(size_t(M * K)), B(size_t(K * N)), C(size_t(M * N)), R(size_t(M * N));
  for (auto& v : A) v = rng.uniform(-1, 1);
  for (auto& v : B) v = rng.uniform(-1, 1);
  gemm<double>(false, false, M, N, K, 1.0, A.data(), K, B.data(), N, 0.0, C.data(), N);
  gemm_reference<double>(false, false, M, N, K, 1.0, A.data(), K, B.data(), N, 0.0, R.data(), N);
  for (size_t i = 0; i < C.size(); ++i) CHECK(std::abs(C[i] - R[i]) < 1e-13);
}

TEST_CASE("backend banner names the backend and threads") {
  CHECK_THAT(startup_banner(), Catch::Contains("Eigen") && Catch::Contains("threads"));
}
