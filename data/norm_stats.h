// Standardisation statistics (docs/model-spec.md §6): per-dimension mean and population standard
// deviation over all frames of a set of sequences; a dimension with sigma < 1e-6 uses sigma = 1
// and is flagged constant. A constant dimension carries no information, so it is not predicted:
// the trainer pins its output to 0 (standardised) and destandardise() writes its mean, exactly as
// the GENEA baselines drop constant channels before training (pymo's ConstantsRemover).
// Accumulation is in double (Welford, merged per sequence) so long corpora do not lose digits.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

namespace gxl {

struct NormStats {
  std::vector<double> mean;
  std::vector<double> std;        // already floored: never below 1e-6
  std::vector<uint8_t> constant;  // 1 where sigma < 1e-6; empty when unknown (stats saved before the flag)

  bool is_constant(int d) const { return !constant.empty() && constant[size_t(d)] != 0; }
  // 1 for every dimension the network predicts, 0 for the constant ones: [dim]
  std::vector<float> predicted_mask() const;

  int dim() const { return int(mean.size()); }
  // In place on [frames, dim] row-major data: (y - mean) / std, and the inverse (constant dims -> mean).
  void standardise(float* data, size_t frames) const;
  void destandardise(float* data, size_t frames) const;
};

class NormAccumulator {
 public:
  explicit NormAccumulator(int dim);
  void add(const float* data, size_t frames);  // [frames, dim] row-major
  size_t count() const { return n_; }
  NormStats finish() const;  // throws if no frame was added

 private:
  int dim_;
  size_t n_ = 0;
  std::vector<double> mean_, m2_;
};

nlohmann::json norm_stats_to_json(const NormStats& s);
NormStats norm_stats_from_json(const nlohmann::json& j);  // errors name the field

}  // namespace gxl
