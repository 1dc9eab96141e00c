#include "data/norm_stats.h"

#include <cmath>

#include "core/error.h"

namespace gxl {

namespace {
constexpr double kMinStd = 1e-6;
}

void NormStats::standardise(float* data, size_t frames) const {
  const size_t D = mean.size();
  for (size_t t = 0; t < frames; ++t)
    for (size_t d = 0; d < D; ++d) data[t * D + d] = float((double(data[t * D + d]) - mean[d]) / std[d]);
}

void NormStats::destandardise(float* data, size_t frames) const {
  const size_t D = mean.size();
  for (size_t t = 0; t < frames; ++t)
    for (size_t d = 0; d < D; ++d)
      data[t * D + d] = is_constant(int(d)) ? float(mean[d]) : float(double(data[t * D + d]) * std[d] + mean[d]);
}

std::vector<float> NormStats::predicted_mask() const {
  std::vector<float> m(mean.size(), 1.f);
  for (size_t d = 0; d < m.size(); ++d)
    if (is_constant(int(d))) m[d] = 0.f;
  return m;
}

NormAccumulator::NormAccumulator(int dim) : dim_(dim), mean_(size_t(dim), 0.0), m2_(size_t(dim), 0.0) {
  GXL_CHECK(dim > 0, "NormAccumulator: dim must be positive, got ", dim);
}

void NormAccumulator::add(const float* data, size_t frames) {
  if (frames == 0) return;
  // Two-pass stats of this block, then Chan's merge into the running totals.
  std::vector<double> bm(size_t(dim_), 0.0), b2(size_t(dim_), 0.0);
  for (size_t t = 0; t < frames; ++t)
    for (int d = 0; d < dim_; ++d) bm[d] += data[t * dim_ + d];
  for (int d = 0; d < dim_; ++d) bm[d] /= double(frames);
  for (size_t t = 0; t < frames; ++t)
    for (int d = 0; d < dim_; ++d) {
      const double r = data[t * dim_ + d] - bm[d];
      b2[d] += r * r;
    }
  const double na = double(n_), nb = double(frames), n = na + nb;
  for (int d = 0; d < dim_; ++d) {
    const double delta = bm[d] - mean_[d];
    mean_[d] += delta * nb / n;
    m2_[d] += b2[d] + delta * delta * na * nb / n;
  }
  n_ += frames;
}

NormStats NormAccumulator::finish() const {
  GXL_CHECK(n_ > 0, "NormAccumulator: no frames added");
  NormStats s;
  s.mean = mean_;
  s.std.resize(size_t(dim_));
  s.constant.assign(size_t(dim_), 0);
  for (int d = 0; d < dim_; ++d) {
    const double sd = std::sqrt(m2_[d] / double(n_));
    s.std[d] = sd < kMinStd ? 1.0 : sd;
    s.constant[size_t(d)] = sd < kMinStd;
  }
  return s;
}

// "constant" lists the flagged dimensions by index; absent in files written before the flag.
nlohmann::json norm_stats_to_json(const NormStats& s) {
  nlohmann::json j{{"mean", s.mean}, {"std", s.std}};
  if (!s.constant.empty()) {
    std::vector<int> idx;
    for (size_t d = 0; d < s.constant.size(); ++d)
      if (s.constant[d]) idx.push_back(int(d));
    j["constant"] = idx;
  }
  return j;
}

NormStats norm_stats_from_json(const nlohmann::json& j) {
  NormStats s;
  for (const char* key : {"mean", "std"}) {
    GXL_CHECK(j.is_object() && j.contains(key), "norm stats json: missing field '", key, "'");
    try {
      (std::string(key) == "mean" ? s.mean : s.std) = j.at(key).get<std::vector<double>>();
    } catch (const nlohmann::json::exception& e) {
      fail("norm stats json: field '", key, "' must be an array of numbers: ", e.what());
    }
  }
  GXL_CHECK(!s.mean.empty() && s.mean.size() == s.std.size(), "norm stats json: 'mean' has ", s.mean.size(),
            " entries and 'std' ", s.std.size(), ", expected the same non-zero count");
  for (size_t d = 0; d < s.std.size(); ++d)
    GXL_CHECK(std::isfinite(s.mean[d]) && std::isfinite(s.std[d]) && s.std[d] >= kMinStd, "norm stats json: dim ", d,
              " has mean ", s.mean[d], " std ", s.std[d], " (std must be finite and >= 1e-6)");
  if (j.contains("constant")) {
    std::vector<int64_t> idx;
    try {
      idx = j.at("constant").get<std::vector<int64_t>>();
    } catch (const nlohmann::json::exception& e) {
      fail("norm stats json: field 'constant' must be an array of dimension indices: ", e.what());
    }
    s.constant.assign(s.mean.size(), 0);
    for (int64_t d : idx) {
      GXL_CHECK(d >= 0 && d < int64_t(s.mean.size()), "norm stats json: 'constant' holds dim ", d, ", outside 0..",
                s.mean.size() - 1);
      GXL_CHECK(s.std[size_t(d)] == 1.0, "norm stats json: 'constant' dim ", d, " has std ", s.std[size_t(d)],
                ", expected the floor value 1");
      s.constant[size_t(d)] = 1;
    }
  }
  return s;
}

}  // namespace gxl
