// The whole objective evaluation of a generated BVH set against a natural one (docs/metrics.md §4): FGD (with
// an extractor) and FGD on raw windows, kinematic statistics and Hellinger distances, and beat consistency
// when speech is given. Files are read and processed in parallel (OpenMP over files); results do not depend
// on the thread count.
//
// Contract:
// - list_bvh(PATH): PATH itself if it is a file, else the *.bvh files in the folder, sorted; none is an error.
// - evaluate_sets returns the JSON object with exactly the keys of docs/metrics.md §4: fgd, fgd_raw,
//   windows_natural, windows_generated, files_natural, files_generated, frames_natural, frames_generated,
//   jerk_natural, jerk_generated, acceleration_natural, acceleration_generated, hellinger_speed,
//   hellinger_acceleration, and with a speech folder bc, bc_natural, bc_shifted, bc_files. fgd is null
//   without an extractor; fgd_raw is null when skipped or when a set has fewer than 2 windows. BC averages
//   over the files with at least one onset (bc_files counts them); speech is SPEECH/<stem of the BVH>.wav.
// - A BVH without one of the 56 GENEA joints, or with fewer than 4 frames, is an error naming it.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "metrics/kinematics.h"

namespace gxl {

struct EvaluationOptions {
  std::string fgd_checkpoint;  // empty: no FGD on features
  std::string speech_dir;      // empty: no beat consistency
  bool fgd_raw = true;
  double speed_bin = 1, speed_top = 200, acc_bin = 10, acc_top = 3000;
  // Called as work proceeds: stage ("files", "fgd"), done, total.
  std::function<void(const std::string&, int64_t, int64_t)> progress;
};

struct EvaluationResult {
  nlohmann::json json;
  Histogram speed_natural, speed_generated, acc_natural, acc_generated;
};

std::vector<std::string> list_bvh(const std::string& path);

EvaluationResult evaluate_sets(const std::vector<std::string>& natural, const std::vector<std::string>& generated,
                               const EvaluationOptions& opt);

}  // namespace gxl
