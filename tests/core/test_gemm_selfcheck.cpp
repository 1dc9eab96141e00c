// The start-up check that decides whether the pinned OpenBLAS SkylakeX kernel may be used.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/gemm.h"

namespace {
// CBLAS-shaped row-major sgemm (no transposes, as the check calls it) over the reference.
void good(int, int, int, int M, int N, int K, float alpha, const float* A, int lda, const float* B, int ldb, float beta,
          float* C, int ldc) {
  gxl::gemm_reference<float>(false, false, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}
// A kernel with a broken edge: the last column comes out wrong, as a miscompiled tail loop would.
void bad_edge(int o, int ta, int tb, int M, int N, int K, float alpha, const float* A, int lda, const float* B, int ldb,
              float beta, float* C, int ldc) {
  good(o, ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
  for (int i = 0; i < M; ++i) C[i * ldc + N - 1] += 0.01f;
}
void nan_out(int, int, int, int M, int N, int, float, const float*, int, const float*, int, float, float* C, int ldc) {
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) C[i * ldc + j] = NAN;
}
}  // namespace

TEST_CASE("gemm: the OpenBLAS start-up self-check accepts a right product and rejects wrong ones", "[gemm]") {
  CHECK(gxl::cblas_sgemm_self_check(good) < 1e-6);
  CHECK(gxl::cblas_sgemm_self_check(bad_edge) > 1e-3);
  CHECK(std::isinf(gxl::cblas_sgemm_self_check(nan_out)));
}
