// The Fréchet distance between Gaussians fitted to two sets of feature vectors (docs/metrics.md §1.5-1.6),
// in double precision:  |mu_a - mu_b|^2 + Tr(S_a) + Tr(S_b) - 2 Tr((S_a S_b)^(1/2)),  covariances with N - 1.
// Tr((S_a S_b)^(1/2)) = sum of sqrt of the eigenvalues (clipped at 0) of a symmetric PSD matrix with the
// spectrum of S_a S_b: S_b^(1/2) S_a S_b^(1/2) when the feature dimension D is the smaller side, else
// (A B^T)(A B^T)^T from the centred samples A [Na, D], B [Nb, D] scaled by 1/sqrt(N - 1), which is
// [Nb, Nb]-sized (the raw-window FGD with fewer windows than 5040 values per window).
#pragma once
#include <cstdint>

namespace gxl {

// a [na, d] and b [nb, d], row-major float samples (na, nb >= 2).
double frechet_distance(const float* a, int64_t na, const float* b, int64_t nb, int64_t d);

}  // namespace gxl
