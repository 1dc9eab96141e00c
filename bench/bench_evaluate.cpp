// The whole `evaluate` pipeline on the size of the GENEA 2023 test set: 70 synthetic one-minute sessions
// (1800 frames at 30 fps, the GENEA skeleton of the bundled sample, values with 2 decimals as in the release)
// against 70 perturbed ones: BVH parsing, positions, kinematics, histograms, windows, the FGD encoder
// (the torch-made fixture of the official architecture) and the Fréchet distance.
//   OMP_NUM_THREADS=2 build/bench/bench_evaluate [--benchmark_filter=raw:0]
// raw:1 adds FGD on the raw 5040-d windows (8260 windows per set: a 5040 x 5040 eigenproblem, minutes).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/rng.h"
#include "data/bvh.h"
#include "metrics/evaluation.h"

using namespace gxl;
namespace fs = std::filesystem;

namespace {
const std::string kDir = (fs::temp_directory_path() / "gxl_bench_evaluate").string();

// Writes natural/ and generated/ once: frame t of session f is the sample's frame (t + 37 f) mod T with a slow
// per-session sway on every rotation; the generated copy adds 1 degree of noise.
void make_sets() {
  if (fs::exists(kDir + "/done")) return;
  const std::string src = std::string(GXL_SOURCE_DIR) + "/testdata/bvh/genea2023_skeleton/sample1.bvh";
  std::ifstream in(src);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string head = text.substr(0, text.find("MOTION"));
  const Bvh b = read_bvh(src);
  for (const char* set : {"natural", "generated"}) fs::create_directories(kDir + "/" + set);
  Rng noise(1);
  for (int f = 0; f < 70; ++f) {
    for (int g = 0; g < 2; ++g) {
      std::string out = head + "MOTION\nFrames: 1800\nFrame Time: 0.0333333\n";
      char buf[32];
      for (int t = 0; t < 1800; ++t) {
        const double* fr = b.frame((t + 37 * f) % b.num_frames);
        for (const BvhNode& n : b.nodes)
          for (size_t k = 0; k < n.channels.size(); ++k) {
            double v = fr[n.first_channel + int(k)];
            if (!is_position(n.channels[k])) {
              v += 4 * std::sin(2 * M_PI * t / (90.0 + f) + double(k));
              if (g) v += noise.normal(0, 1);
            }
            std::snprintf(buf, sizeof buf, "%.2f ", v);
            out += buf;
          }
        out.back() = '\n';
      }
      std::ofstream o(kDir + (g ? "/generated/" : "/natural/") + "session" + std::to_string(f) + ".bvh");
      o << out;
    }
  }
  std::ofstream(kDir + "/done") << "ok\n";
}

void BM_evaluate(benchmark::State& st) {
  make_sets();
  const std::vector<std::string> nat = list_bvh(kDir + "/natural"), gen = list_bvh(kDir + "/generated");
  EvaluationOptions opt;
  opt.fgd_checkpoint = std::string(GXL_SOURCE_DIR) + "/testdata/torch/embedding_net.pt";
  opt.fgd_raw = st.range(0) != 0;
  double fgd = 0;
  for (auto _ : st) {
    const EvaluationResult r = evaluate_sets(nat, gen, opt);
    fgd = r.json["fgd"].get<double>();
    st.counters["windows"] = r.json["windows_natural"].get<double>();
  }
  st.counters["fgd"] = fgd;
}
BENCHMARK(BM_evaluate)
    ->ArgName("raw")
    ->Arg(0)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK(BM_evaluate)
    ->ArgName("raw")
    ->Arg(1)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
}  // namespace

BENCHMARK_MAIN();
