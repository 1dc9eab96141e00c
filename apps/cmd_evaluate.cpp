// gesturexl evaluate: objective metrics of a generated BVH set against a natural one (docs/metrics.md): FGD as
// the GENEA Challenge 2023 computes it, kinematic statistics with Hellinger distances of the speed and
// acceleration histograms, and beat consistency with speech. One table on stdout, the JSON object, two PNGs.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/histogram_plot.h"
#include "apps/progress.h"
#include "core/error.h"
#include "data/bvh.h"
#include "metrics/evaluation.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;

void write_json_atomic(const std::string& path, const nlohmann::json& j) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    GXL_CHECK(f, "evaluate: cannot write ", tmp);
    f << j.dump(2) << "\n";
    GXL_CHECK(f.good(), "evaluate: write to ", tmp, " failed");
  }
  fs::rename(tmp, path);
}

std::string cell(const nlohmann::json& v) {
  if (v.is_null()) return "-";
  char b[64];
  if (v.is_number_integer() || v.is_number_unsigned()) {
    std::snprintf(b, sizeof b, "%lld", v.get<long long>());
  } else {
    const double d = v.get<double>();
    std::snprintf(b, sizeof b, std::abs(d) >= 1e5 || (d != 0 && std::abs(d) < 1e-3) ? "%.4e" : "%.4f", d);
  }
  return b;
}
}  // namespace

int cmd_evaluate(int argc, char** argv) {
  Args a("evaluate",
         {{"--natural", true, "natural (reference) BVH: a folder of .bvh files or one file"},
          {"--generated", true, "generated BVH: a folder of .bvh files or one file"},
          {"--speech", true, "folder with <stem>.wav for each BVH: adds beat consistency"},
          {"--fgd-checkpoint", true, "FGD extractor: the official model_checkpoint_30.bin, or fgd-train's output"},
          {"--json", true, "write the metrics as one JSON object to this file"},
          {"--plots", true, "write speed_histogram.png and acceleration_histogram.png to this folder"},
          {"--no-fgd-raw", false, "skip FGD on raw windows (5040-d; the slow part on large sets)"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s", a.usage("--natural DIR --generated DIR [--speech DIR] [--fgd-checkpoint FILE] [--json OUT] "
                              "[--plots DIR]",
                              "  gesturexl evaluate --natural data/val/bvh --generated out/val \\\n"
                              "      --fgd-checkpoint model_checkpoint_30.bin --json metrics.json --plots plots/\n")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  const std::vector<std::string> nat = list_bvh(a.str("--natural")), gen = list_bvh(a.str("--generated"));
  EvaluationOptions opt;
  opt.fgd_checkpoint = a.str("--fgd-checkpoint", "");
  opt.speech_dir = a.str("--speech", "");
  opt.fgd_raw = !a.has("--no-fgd-raw");
  if (a.has("--json"))
    for (const auto& in : nat) check_not_same_file(a.str("--json"), in);
  const bool show = nat.size() + gen.size() >= 8;  // a bar only on sets long enough to wait for
  std::unique_ptr<Progress> files, fgd;
  opt.progress = [&](const std::string& stage, int64_t done, int64_t total) {
    if (!show) return;
    auto& p = stage == "files" ? files : fgd;
    if (!p)
      p = std::make_unique<Progress>(total, stage == "files" ? "evaluate: files" : "evaluate: FGD windows", stderr);
    p->update(done);
    if (done == total) p->finish();
  };
  const EvaluationResult r = evaluate_sets(nat, gen, opt);
  const nlohmann::json& j = r.json;
  std::printf("%-26s %14s %14s\n", "metric", "natural", "generated");
  auto row = [&](const char* name, const char* kn, const char* kg) {
    std::printf("%-26s %14s %14s\n", name, kn ? cell(j[kn]).c_str() : "", cell(j[kg]).c_str());
  };
  row("files", "files_natural", "files_generated");
  row("frames", "frames_natural", "frames_generated");
  row("FGD windows", "windows_natural", "windows_generated");
  row("FGD", nullptr, "fgd");
  row("FGD on raw windows", nullptr, "fgd_raw");
  row("jerk (cm/s^3)", "jerk_natural", "jerk_generated");
  row("acceleration (cm/s^2)", "acceleration_natural", "acceleration_generated");
  row("Hellinger speed", nullptr, "hellinger_speed");
  row("Hellinger acceleration", nullptr, "hellinger_acceleration");
  if (j.contains("bc")) {
    row("beat consistency", "bc_natural", "bc");
    row("BC, motion shifted 1 s", nullptr, "bc_shifted");
    row("BC files (with onsets)", nullptr, "bc_files");
  }
  if (opt.fgd_checkpoint.empty()) std::printf("(no --fgd-checkpoint: FGD on features not computed)\n");
  if (a.has("--json")) {
    write_json_atomic(a.str("--json"), j);
    std::printf("wrote %s\n", a.str("--json").c_str());
  }
  if (a.has("--plots")) {
    const fs::path dir = a.str("--plots");
    fs::create_directories(dir);
    write_histogram_png((dir / "speed_histogram.png").string(), "joint speed", "speed (cm/s)", r.speed_natural.width,
                        r.speed_natural.counts, r.speed_generated.counts);
    write_histogram_png((dir / "acceleration_histogram.png").string(), "joint acceleration", "acceleration (cm/s^2)",
                        r.acc_natural.width, r.acc_natural.counts, r.acc_generated.counts);
    std::printf("wrote %s and %s\n", (dir / "speed_histogram.png").c_str(),
                (dir / "acceleration_histogram.png").c_str());
  }
  return 0;
}

}  // namespace gxl::app
