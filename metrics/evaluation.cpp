#include "metrics/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>

#include "core/error.h"
#include "data/bvh.h"
#include "metrics/beat_consistency.h"
#include "metrics/fgd.h"
#include "metrics/frechet.h"
#include "metrics/hellinger.h"

namespace gxl {

namespace fs = std::filesystem;

std::vector<std::string> list_bvh(const std::string& path) {
  GXL_CHECK(fs::exists(path), "evaluate: '", path, "' not found");
  if (fs::is_regular_file(path)) return {path};
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(path))
    if (e.is_regular_file() && e.path().extension() == ".bvh") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  GXL_CHECK(!out.empty(), "evaluate: no .bvh file in '", path, "'");
  return out;
}

namespace {
// What one file contributes.
struct FileResult {
  KinematicStats stats;
  int frames = 0;
  Histogram speed, acc;
  std::vector<float> windows;
  int64_t n_windows = 0;
  double bc = NAN, bc_shifted = NAN;
};

struct SetResult {
  std::vector<FileResult> files;
  Histogram speed, acc;
  std::vector<float> windows;
  int64_t n_windows = 0, frames = 0;
  double jerk = 0, acceleration = 0;
};

SetResult process_set(const std::vector<std::string>& paths, const EvaluationOptions& opt, const FgdNorm& norm,
                      bool shifted_bc, std::atomic<int64_t>& done, int64_t total) {
  SetResult s;
  s.files.resize(paths.size());
  std::vector<std::string> errors(paths.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t i = 0; i < paths.size(); ++i) {
    try {
      FileResult& r = s.files[i];
      const Bvh bvh = read_bvh(paths[i]);
      JointPositions x, px;
      both_joint_positions(bvh, paths[i], x, px);
      r.frames = x.frames;
      r.stats = kinematic_stats(x);
      r.speed = Histogram(opt.speed_bin, opt.speed_top);
      r.acc = Histogram(opt.acc_bin, opt.acc_top);
      add_speeds(r.speed, x);
      add_accelerations(r.acc, x);
      r.n_windows = fgd_windows(px, norm, r.windows);
      if (!opt.speech_dir.empty()) {
        const std::string wav = (fs::path(opt.speech_dir) / (fs::path(paths[i]).stem().string() + ".wav")).string();
        GXL_CHECK(fs::exists(wav), "evaluate: ", paths[i], ": no speech file ", wav);
        const std::vector<double> on = speech_onsets(wav);
        r.bc = beat_consistency(on, motion_beats(x));
        if (shifted_bc) r.bc_shifted = beat_consistency(on, motion_beats(x, 1.0));
      }
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
    const int64_t d = ++done;
#pragma omp critical(gxl_evaluate_progress)
    if (opt.progress) opt.progress("files", d, total);
  }
  for (auto& e : errors) GXL_CHECK(e.empty(), e);
  s.speed = Histogram(opt.speed_bin, opt.speed_top);
  s.acc = Histogram(opt.acc_bin, opt.acc_top);
  for (FileResult& r : s.files) {  // in file order, so results do not depend on scheduling
    for (size_t b = 0; b < s.speed.counts.size(); ++b) s.speed.counts[b] += r.speed.counts[b];
    for (size_t b = 0; b < s.acc.counts.size(); ++b) s.acc.counts[b] += r.acc.counts[b];
    s.windows.insert(s.windows.end(), r.windows.begin(), r.windows.end());
    std::vector<float>().swap(r.windows);
    s.n_windows += r.n_windows;
    s.frames += r.frames;
    s.jerk += r.stats.jerk / double(s.files.size());
    s.acceleration += r.stats.acceleration / double(s.files.size());
  }
  return s;
}

// Mean of the finite values and how many there were.
std::pair<double, int> finite_mean(const std::vector<FileResult>& f, double FileResult::*m) {
  double s = 0;
  int n = 0;
  for (const auto& r : f)
    if (std::isfinite(r.*m)) s += r.*m, ++n;
  return {n ? s / n : NAN, n};
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
}  // namespace

EvaluationResult evaluate_sets(const std::vector<std::string>& natural, const std::vector<std::string>& generated,
                               const EvaluationOptions& opt) {
  GXL_CHECK(!natural.empty() && !generated.empty(), "evaluate: both sets need at least one BVH file");
  FgdExtractor ex;
  const bool fgd = !opt.fgd_checkpoint.empty();
  if (fgd) ex = FgdExtractor::load(opt.fgd_checkpoint);
  const FgdNorm& norm = fgd ? ex.norm : genea2023_fgd_norm();
  std::atomic<int64_t> done{0};
  const int64_t total = int64_t(natural.size() + generated.size());
  SetResult N = process_set(natural, opt, norm, false, done, total);
  SetResult G = process_set(generated, opt, norm, true, done, total);

  nlohmann::json j;
  j["fgd"] = nullptr;
  if (fgd && N.n_windows >= 2 && G.n_windows >= 2) {
    const int64_t nw = N.n_windows + G.n_windows;
    auto prog = [&](int64_t base) {
      return [&, base](int64_t d) {
        if (opt.progress) opt.progress("fgd", base + d, nw);
      };
    };
    const std::vector<float> fn = ex.encode(N.windows, 512, prog(0));
    const std::vector<float> fg = ex.encode(G.windows, 512, prog(N.n_windows));
    j["fgd"] = frechet_distance(fg.data(), G.n_windows, fn.data(), N.n_windows, 32);
  }
  j["fgd_raw"] = nullptr;
  if (opt.fgd_raw && N.n_windows >= 2 && G.n_windows >= 2)
    j["fgd_raw"] = frechet_distance(G.windows.data(), G.n_windows, N.windows.data(), N.n_windows, kFgdWindow * kFgdDim);
  j["windows_natural"] = N.n_windows;
  j["windows_generated"] = G.n_windows;
  j["files_natural"] = natural.size();
  j["files_generated"] = generated.size();
  j["frames_natural"] = N.frames;
  j["frames_generated"] = G.frames;
  j["jerk_natural"] = N.jerk;
  j["jerk_generated"] = G.jerk;
  j["acceleration_natural"] = N.acceleration;
  j["acceleration_generated"] = G.acceleration;
  j["hellinger_speed"] = hellinger_distance(N.speed.counts, G.speed.counts);
  j["hellinger_acceleration"] = hellinger_distance(N.acc.counts, G.acc.counts);
  if (!opt.speech_dir.empty()) {
    auto [bc, files] = finite_mean(G.files, &FileResult::bc);
    j["bc"] = num(bc);
    j["bc_natural"] = num(finite_mean(N.files, &FileResult::bc).first);
    j["bc_shifted"] = num(finite_mean(G.files, &FileResult::bc_shifted).first);
    j["bc_files"] = files;
  }
  EvaluationResult r;
  r.json = j;
  r.speed_natural = N.speed;
  r.speed_generated = G.speed;
  r.acc_natural = N.acc;
  r.acc_generated = G.acc;
  return r;
}

}  // namespace gxl
