// One GEMM for every matrix product in GestureXL (forward and both backward products).
//   C[M,N] = alpha * op(A) * op(B) + beta * C, row-major, op(X) = X or X^T.
//   A is [M,K] (or [K,M] when ta), B is [K,N] (or [N,K] when tb); lda/ldb/ldc are row strides.
// beta = 1 accumulates, which is how backward products add into gradients.
#pragma once
#include <cstdint>
#include <string>

namespace gxl {

template <class T>
void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B, int64_t ldb,
          T beta, T* C, int64_t ldc);

// The oracle: plain triple loop with double accumulation. For tests, not for speed.
template <class T>
void gemm_reference(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
                    int64_t ldb, T beta, T* C, int64_t ldc);

// Backend and threads. The GEMM is OpenBLAS's OpenMP build (loaded at the first call, SkylakeX kernel on
// AVX-512 unless OPENBLAS_CORETYPE is set) with Eigen (built with -march=native) as the fallback, or forced
// with GXL_GEMM=eigen. Both share the OpenMP pool of our own kernels: one owner of threads. Inside an OpenMP
// parallel region the GEMM runs single-threaded, so nested parallelism never oversubscribes.
// When GestureXL pins the SkylakeX kernel itself (OPENBLAS_CORETYPE unset), start-up first checks one sgemm
// against gemm_reference (cblas_sgemm_self_check); a relative error of 1e-4 or more (or a NaN) falls back to
// Eigen with a warning on stderr. A user-set OPENBLAS_CORETYPE is used as it is, unchecked.
std::string gemm_backend();  // e.g. "OpenBLAS 0.3.21 ... core SkylakeX, fallback Eigen 3.4.0 (AVX512, FMA)"
int compute_threads();
// The start-up check on a CBLAS-shaped sgemm: max |C - reference| / (1 + |reference|) of one product.
using cblas_sgemm_ptr = void (*)(int, int, int, int, int, int, float, const float*, int, const float*, int, float,
                                 float*, int);
double cblas_sgemm_self_check(cblas_sgemm_ptr f);
void set_compute_threads(int n);  // sets OpenMP and Eigen together
// One line for the start of every app and benchmark.
std::string startup_banner();

}  // namespace gxl
