// The z-scoring of FGD windows: 168 means and standard deviations (56 joints x [x, y, z]).
// genea2023_fgd_norm() is the challenge's hard-coded normalisation (docs/metrics.md §1.3), which the official
// extractor was trained with; fgd-train computes its own from the data and saves it with the weights.
#pragma once
#include <vector>

namespace gxl {

struct FgdNorm {
  std::vector<double> mean, std;
};

const FgdNorm& genea2023_fgd_norm();

}  // namespace gxl
