// FGD as the GENEA Challenge 2023 computes it (docs/metrics.md §1): windows of PyMO positions, z-scored with
// the extractor's normalisation, encoded by the extractor in eval mode, and the Fréchet distance of the two
// sets' features (and of the raw windows).
//
// Contract:
// - fgd_windows appends the windows of one file: for i in range(0, T - 30, 15), (X[i:i+30] - mean) / std in
//   double, stored as float32 (as torch.Tensor does), [30, 168] each; the window ending exactly at T is left out
//   (the challenge's quirk). Returns the number appended.
// - FgdExtractor::load takes the official torch checkpoint (normalisation: the challenge's hard-coded one) or a
//   safetensors file; fgd-train's holds "norm.mean" / "norm.std" [168], which are then used instead.
// - encode runs the encoder in float32 in batches of `batch` windows; windows [n, 30, 168] -> features [n, 32].
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "metrics/embedding_net.h"
#include "metrics/fgd_norm.h"
#include "metrics/kinematics.h"

namespace gxl {

constexpr int64_t kFgdWindow = 30, kFgdStride = 15, kFgdDim = 168;

int64_t fgd_windows(const JointPositions& pymo, const FgdNorm& norm, std::vector<float>& out);

struct FgdExtractor {
  EmbeddingNet<float> net{kFgdDim};
  FgdNorm norm;
  std::string path;
  bool own_norm = false;  // norm came from the file (fgd-train), not the challenge's constants

  static FgdExtractor load(const std::string& path);
  // progress(done) is called after each batch, if given.
  std::vector<float> encode(const std::vector<float>& windows, int64_t batch = 512,
                            const std::function<void(int64_t)>& progress = {});
};

}  // namespace gxl
