#include "core/gemm.h"

#include <omp.h>

#include <Eigen/Core>
#include <sstream>

#include "core/error.h"

namespace gxl {

namespace {
template <class T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using CMap = Eigen::Map<const RowMat<T>, 0, Eigen::OuterStride<>>;
template <class T>
using MMap = Eigen::Map<RowMat<T>, 0, Eigen::OuterStride<>>;

template <class T, class PA, class PB>
void product(MMap<T>& C, const PA& a, const PB& b, T alpha, T beta) {
  if (beta == T(0)) {
    C.noalias() = alpha * (a * b);
  } else {
    if (beta != T(1)) C *= beta;
    C.noalias() += alpha * (a * b);
  }
}
}  // namespace

template <class T>
void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
          int64_t ldb, T beta, T* C, int64_t ldc) {
  GXL_CHECK(M >= 0 && N >= 0 && K >= 0, "gemm: negative size M=", M, " N=", N, " K=", K);
  if (M == 0 || N == 0) return;
  MMap<T> c(C, M, N, Eigen::OuterStride<>(ldc));
  if (K == 0) {
    if (beta == T(0)) c.setZero(); else c *= beta;
    return;
  }
  CMap<T> a(A, ta ? K : M, ta ? M : K, Eigen::OuterStride<>(lda));
  CMap<T> b(B, tb ? N : K, tb ? K : N, Eigen::OuterStride<>(ldb));
  if (!ta && !tb) product<T>(c, a, b, alpha, beta);
  else if (!ta && tb) product<T>(c, a, b.transpose(), alpha, beta);
  else if (ta && !tb) product<T>(c, a.transpose(), b, alpha, beta);
  else product<T>(c, a.transpose(), b.transpose(), alpha, beta);
}

template <class T>
void gemm_reference(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda,
                    const T* B, int64_t ldb, T beta, T* C, int64_t ldc) {
  for (int64_t i = 0; i < M; ++i)
    for (int64_t j = 0; j < N; ++j) {
      double s = 0;
      for (int64_t k = 0; k < K; ++k) {
        double av = ta ? A[k * lda + i] : A[i * lda + k];
        double bv = tb ? B[j * ldb + k] : B[k * ldb + j];
        s += av * bv;
      }
      double prev = beta == T(0) ? 0.0 : double(beta) * double(C[i * ldc + j]);
      C[i * ldc + j] = T(double(alpha) * s + prev);
    }
}

template void gemm<float>(bool, bool, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*,
                          int64_t, float, float*, int64_t);
template void gemm<double>(bool, bool, int64_t, int64_t, int64_t, double, const double*, int64_t,
                           const double*, int64_t, double, double*, int64_t);
template void gemm_reference<float>(bool, bool, int64_t, int64_t, int64_t, float, const float*, int64_t,
                                    const float*, int64_t, float, float*, int64_t);
template void gemm_reference<double>(bool, bool, int64_t, int64_t, int64_t, double, const double*, int64_t,
                                     const double*, int64_t, double, double*, int64_t);

std::string gemm_backend() {
  std::ostringstream os;
  os << "Eigen " << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << " ("
     << Eigen::SimdInstructionSetsInUse() << ")";
  return os.str();
}

int compute_threads() { return omp_get_max_threads(); }

void set_compute_threads(int n) {
  GXL_CHECK(n >= 1, "set_compute_threads: need at least one thread, got ", n);
  omp_set_num_threads(n);
  Eigen::setNbThreads(n);
}

std::string startup_banner() {
  std::ostringstream os;
  os << "gemm: " << gemm_backend() << ", " << compute_threads() << " OpenMP threads (Eigen uses "
     << Eigen::nbThreads() << ")";
  return os.str();
}

}  // namespace gxl
