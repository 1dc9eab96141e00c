#include "metrics/frechet.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace gxl {

namespace {
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

// Centred samples scaled by 1/sqrt(n - 1), so that C^T C is the covariance; the mean goes to mu.
Mat centred(const float* x, int64_t n, int64_t d, Vec& mu) {
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> X(x, n, d);
  Mat c = X.cast<double>();
  mu = c.colwise().mean().transpose();
  c.rowwise() -= mu.transpose();
  c /= std::sqrt(double(n - 1));
  return c;
}

double sum_sqrt_eigenvalues(const Mat& m) {
  Eigen::SelfAdjointEigenSolver<Mat> es(m, Eigen::EigenvaluesOnly);
  GXL_CHECK(es.info() == Eigen::Success, "frechet_distance: the eigenvalue solver did not converge");
  double s = 0;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) s += std::sqrt(std::max(0.0, es.eigenvalues()[i]));
  return s;
}
}  // namespace

double frechet_distance(const float* a, int64_t na, const float* b, int64_t nb, int64_t d) {
  GXL_CHECK(na >= 2 && nb >= 2 && d >= 1, "frechet_distance: needs at least 2 samples per set, got ", na, " and ", nb);
  Vec mua, mub;
  const Mat A = centred(a, na, d, mua), B = centred(b, nb, d, mub);
  const double tra = A.squaredNorm(), trb = B.squaredNorm();  // Tr(S) = sum of squares of the scaled samples
  double trsqrt;
  if (d <= nb) {
    const Mat Sa = A.transpose() * A, Sb = B.transpose() * B;
    Eigen::SelfAdjointEigenSolver<Mat> es(Sb);
    GXL_CHECK(es.info() == Eigen::Success, "frechet_distance: the eigenvalue solver did not converge");
    const Vec r = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    const Mat root = es.eigenvectors() * r.asDiagonal() * es.eigenvectors().transpose();  // S_b^(1/2)
    trsqrt = sum_sqrt_eigenvalues(root * Sa * root);
  } else {
    // nonzero eig(S_a S_b) = eig(A^T A B^T B) = eig(B A^T A B^T) = eig(C C^T), C = B A^T [nb, na]
    const Mat C = B * A.transpose();
    trsqrt = sum_sqrt_eigenvalues(C * C.transpose());
  }
  return (mua - mub).squaredNorm() + tra + trb - 2 * trsqrt;
}

}  // namespace gxl
