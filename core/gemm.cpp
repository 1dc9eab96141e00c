#include "core/gemm.h"

#include <dlfcn.h>
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace gxl {

namespace {
template <class T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using CMap = Eigen::Map<const RowMat<T>, 0, Eigen::OuterStride<>>;
template <class T>
using MMap = Eigen::Map<RowMat<T>, 0, Eigen::OuterStride<>>;

// OpenBLAS, OpenMP build, loaded at the first GEMM. Why: on this AVX-512 CPU its SkylakeX sgemm runs 1.5-3x
// Eigen's (docs/performance.md), and the OpenMP build shares our libgomp pool: one owner of threads, and a
// call from inside a parallel region runs single-threaded. The pthread build (Debian's default alternative)
// is refused: its spinning workers would fight our OpenMP threads. Loaded with dlopen because OpenBLAS
// reads OPENBLAS_CORETYPE when it loads, and 0.3.21 does not know this CPU (it falls back to Haswell).
// GXL_GEMM=eigen, or no usable library, keeps Eigen.
constexpr int kRowMajor = 101, kNoTrans = 111, kTrans = 112;  // CBLAS enums
template <class T>
using cblas_gemm_fn = void (*)(int, int, int, int, int, int, T, const T*, int, const T*, int, T, T*, int);

}  // namespace

// A 67x45x53 product with alpha and beta, compared with the double-precision reference: big enough to run
// the packed kernels and their edge cases, small enough for start-up.
double cblas_sgemm_self_check(cblas_sgemm_ptr f) {
  constexpr int M = 67, N = 45, K = 53;
  std::vector<float> A(M * K), B(K * N), C(M * N), R(M * N);
  uint32_t s = 12345;
  auto rnd = [&] {
    s = s * 1664525u + 1013904223u;
    return float(int(s >> 9) % 2001 - 1000) / 1000.f;
  };
  for (auto& x : A) x = rnd();
  for (auto& x : B) x = rnd();
  for (auto& x : C) x = rnd();
  R = C;
  f(kRowMajor, kNoTrans, kNoTrans, M, N, K, 0.75f, A.data(), K, B.data(), N, 0.5f, C.data(), N);
  gemm_reference<float>(false, false, M, N, K, 0.75f, A.data(), K, B.data(), N, 0.5f, R.data(), N);
  double worst = 0;
  for (size_t i = 0; i < C.size(); ++i) {
    const double e = std::fabs(double(C[i]) - double(R[i])) / (1.0 + std::fabs(double(R[i])));
    worst = std::isfinite(e) ? std::max(worst, e) : INFINITY;
  }
  return worst;
}

namespace {

struct OpenBlas {
  cblas_gemm_fn<float> sgemm = nullptr;
  cblas_gemm_fn<double> dgemm = nullptr;
  void (*set_num_threads)(int) = nullptr;
  std::string name;  // for the banner, empty when not in use
};

OpenBlas load_openblas() {
  OpenBlas b;
  const char* want = std::getenv("GXL_GEMM");
  if (want && std::strcmp(want, "eigen") == 0) return b;
  __builtin_cpu_init();
  // A value the user set is respected as it is; only our own pin is checked below.
  const bool pinned = !std::getenv("OPENBLAS_CORETYPE") && __builtin_cpu_supports("avx512f") &&
                      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
                      __builtin_cpu_supports("avx512dq");
  if (pinned) setenv("OPENBLAS_CORETYPE", "SKYLAKEX", 0);
  const char* path = std::getenv("GXL_OPENBLAS");
  if (!path) path = "/usr/lib/x86_64-linux-gnu/openblas-openmp/libopenblas.so.0";
  void* h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!h) return b;
  auto parallel = reinterpret_cast<int (*)()>(dlsym(h, "openblas_get_parallel"));
  auto core = reinterpret_cast<char* (*)()>(dlsym(h, "openblas_get_corename"));
  auto config = reinterpret_cast<char* (*)()>(dlsym(h, "openblas_get_config"));
  b.sgemm = reinterpret_cast<cblas_gemm_fn<float>>(dlsym(h, "cblas_sgemm"));
  b.dgemm = reinterpret_cast<cblas_gemm_fn<double>>(dlsym(h, "cblas_dgemm"));
  b.set_num_threads = reinterpret_cast<void (*)(int)>(dlsym(h, "openblas_set_num_threads"));
  if (!parallel || parallel() != 2 || !b.sgemm || !b.dgemm || !b.set_num_threads) {  // 2 = OpenMP build
    dlclose(h);
    return OpenBlas{};
  }
  b.set_num_threads(omp_get_max_threads());
  // Some processors compute wrong results with some OpenBLAS builds' SkylakeX kernel: check one product.
  if (pinned) {
    const double err = cblas_sgemm_self_check(b.sgemm);
    if (!(err < 1e-4)) {
      std::fprintf(stderr,
                   "warning: OpenBLAS with the SkylakeX kernel (pinned because OPENBLAS_CORETYPE is unset) computed a "
                   "wrong product at start-up (relative error %g); using Eigen. Set OPENBLAS_CORETYPE to choose the "
                   "kernel yourself.\n",
                   err);
      return OpenBlas{};  // the library stays loaded: it may own threads already
    }
  }
  b.name = std::string(config ? config() : "OpenBLAS") + " core " + (core ? core() : "?");
  return b;
}

const OpenBlas& openblas() {
  static const OpenBlas b = load_openblas();
  return b;
}

// C(MxN) = alpha op(A) op(B) + beta C through CBLAS; false if OpenBLAS is not in use or would reject the strides.
template <class T>
bool openblas_gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
                   int64_t ldb, T beta, T* C, int64_t ldc) {
  const OpenBlas& b = openblas();
  cblas_gemm_fn<T> f;
  if constexpr (std::is_same_v<T, float>)
    f = b.sgemm;
  else
    f = b.dgemm;
  if (!f) return false;
  constexpr int64_t kMax = 0x7fffffff;  // CBLAS takes int
  if (M > kMax || N > kMax || K > kMax || lda > kMax || ldb > kMax || ldc > kMax) return false;
  if (lda < (ta ? M : K) || ldb < (tb ? K : N) || ldc < N) return false;
  f(kRowMajor, ta ? kTrans : kNoTrans, tb ? kTrans : kNoTrans, int(M), int(N), int(K), alpha, A, int(lda), B, int(ldb),
    beta, C, int(ldc));
  return true;
}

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
void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B, int64_t ldb,
          T beta, T* C, int64_t ldc) {
  GXL_CHECK(M >= 0 && N >= 0 && K >= 0, "gemm: negative size M=", M, " N=", N, " K=", K);
  if (M == 0 || N == 0) return;
  MMap<T> c(C, M, N, Eigen::OuterStride<>(ldc));
  if (K == 0) {
    if (beta == T(0))
      c.setZero();
    else
      c *= beta;
    return;
  }
  if (openblas_gemm<T>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc)) return;
  CMap<T> a(A, ta ? K : M, ta ? M : K, Eigen::OuterStride<>(lda));
  CMap<T> b(B, tb ? N : K, tb ? K : N, Eigen::OuterStride<>(ldb));
  if (!ta && !tb)
    product<T>(c, a, b, alpha, beta);
  else if (!ta && tb)
    product<T>(c, a, b.transpose(), alpha, beta);
  else if (ta && !tb)
    product<T>(c, a.transpose(), b, alpha, beta);
  else
    product<T>(c, a.transpose(), b.transpose(), alpha, beta);
}

template <class T>
void gemm_reference(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
                    int64_t ldb, T beta, T* C, int64_t ldc) {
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

template void gemm<float>(bool, bool, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*, int64_t,
                          float, float*, int64_t);
template void gemm<double>(bool, bool, int64_t, int64_t, int64_t, double, const double*, int64_t, const double*,
                           int64_t, double, double*, int64_t);
template void gemm_reference<float>(bool, bool, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*,
                                    int64_t, float, float*, int64_t);
template void gemm_reference<double>(bool, bool, int64_t, int64_t, int64_t, double, const double*, int64_t,
                                     const double*, int64_t, double, double*, int64_t);

std::string gemm_backend() {
  std::ostringstream os;
  const OpenBlas& b = openblas();
  if (!b.name.empty()) os << b.name << ", fallback ";
  os << "Eigen " << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << " ("
     << Eigen::SimdInstructionSetsInUse() << ")";
  return os.str();
}

int compute_threads() { return omp_get_max_threads(); }

void set_compute_threads(int n) {
  GXL_CHECK(n >= 1, "set_compute_threads: need at least one thread, got ", n);
  omp_set_num_threads(n);
  Eigen::setNbThreads(n);
  if (openblas().set_num_threads) openblas().set_num_threads(n);
}

std::string startup_banner() {
  std::ostringstream os;
  os << "gemm: " << gemm_backend() << ", " << compute_threads() << " OpenMP threads (Eigen uses " << Eigen::nbThreads()
     << ")";
  return os.str();
}

}  // namespace gxl
