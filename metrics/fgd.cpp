#include "metrics/fgd.h"

#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "core/safetensors.h"

namespace gxl {

int64_t fgd_windows(const JointPositions& x, const FgdNorm& norm, std::vector<float>& out) {
  GXL_CHECK(norm.mean.size() == size_t(kFgdDim) && norm.std.size() == size_t(kFgdDim),
            "fgd_windows: normalisation must have 168 means and stds");
  int64_t n = 0;
  for (int64_t i = 0; i < int64_t(x.frames) - kFgdWindow; i += kFgdStride, ++n)
    for (int64_t t = i; t < i + kFgdWindow; ++t) {
      const double* row = x.p.data() + size_t(t) * kFgdDim;
      for (int64_t c = 0; c < kFgdDim; ++c) out.push_back(float((row[c] - norm.mean[size_t(c)]) / norm.std[size_t(c)]));
    }
  return n;
}

FgdExtractor FgdExtractor::load(const std::string& path) {
  FgdExtractor e;
  e.path = path;
  e.net.load(path);
  e.norm = genea2023_fgd_norm();
  std::FILE* f = std::fopen(path.c_str(), "rb");
  char m[2] = {};
  const bool zip = f && std::fread(m, 1, 2, f) == 2 && m[0] == 'P' && m[1] == 'K';
  if (f) std::fclose(f);
  if (!zip) {
    const SafetensorsFile sf = SafetensorsFile::open(path);
    if (sf.contains("norm.mean") || sf.contains("norm.std")) {
      GXL_CHECK(sf.contains("norm.mean") && sf.contains("norm.std") && sf.entry("norm.mean").numel() == kFgdDim &&
                    sf.entry("norm.std").numel() == kFgdDim,
                path, ": norm.mean and norm.std must both be present with 168 values");
      const std::vector<float> mu = sf.read_f32("norm.mean"), sd = sf.read_f32("norm.std");
      e.norm.mean.assign(mu.begin(), mu.end());
      e.norm.std.assign(sd.begin(), sd.end());
      e.own_norm = true;
    }
  }
  return e;
}

std::vector<float> FgdExtractor::encode(const std::vector<float>& windows, int64_t batch,
                                        const std::function<void(int64_t)>& progress) {
  const int64_t per = kFgdWindow * kFgdDim, n = int64_t(windows.size()) / per;
  std::vector<float> out(size_t(n * EmbeddingNet<float>::kFeatures));
  Tape<float> tape;
  Rng rng(0);
  for (int64_t b0 = 0; b0 < n; b0 += batch) {
    const int64_t nb = std::min(batch, n - b0);
    tape.clear();
    NoGradGuard<float> ng(tape);
    Context<float> ctx{tape, net.params(), rng, false};
    Var<float> x = tape.input({nb, kFgdWindow, kFgdDim}, windows.data() + b0 * per, false);
    Var<float> z = net.encode(ctx, x);
    std::memcpy(out.data() + b0 * 32, z.data(), sizeof(float) * size_t(nb * 32));
    if (progress) progress(b0 + nb);
  }
  return out;
}

}  // namespace gxl
