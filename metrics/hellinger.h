// Hellinger distance between two histograms, each normalised to sum 1 (docs/metrics.md §2):
// H = sqrt(1 - sum_i sqrt(p_i q_i)), in [0, 1]. Different lengths or an empty histogram are errors.
#pragma once
#include <vector>

namespace gxl {

double hellinger_distance(const std::vector<double>& p, const std::vector<double>& q);

}  // namespace gxl
