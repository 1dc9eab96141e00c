#include "apps/histogram_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "apps/loss_plot.h"
#include "core/error.h"

namespace gxl::app {

void write_histogram_png(const std::string& path, const std::vector<double>& natural,
                         const std::vector<double>& generated) {
  constexpr int W = 720, H = 420, ML = 40, MR = 20, MT = 20, MB = 30;
  GXL_CHECK(!natural.empty() && natural.size() == generated.size(), "histogram plot ", path, ": ", natural.size(),
            " and ", generated.size(), " bins");
  std::vector<uint8_t> rgb(size_t(W * H * 3), 255);
  auto put = [&](int x, int y, uint8_t r, uint8_t g, uint8_t b) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    uint8_t* p = &rgb[size_t((y * W + x) * 3)];
    p[0] = r, p[1] = g, p[2] = b;
  };
  double top = 1;
  for (const auto* h : {&natural, &generated})
    for (double c : *h) top = std::max(top, std::log10(1 + c));
  top = std::ceil(top);
  const int pw = W - ML - MR, ph = H - MT - MB;
  auto ypix = [&](double c) { return MT + ph - int(std::lround(std::log10(1 + c) / top * ph)); };
  for (int d = 0; d <= int(top); ++d)  // decades of counts
    for (int x = ML; x < ML + pw; ++x) put(x, MT + ph - int(std::lround(d / top * ph)), 210, 210, 210);
  for (int k = 0; k <= 10; ++k)  // tenths of the range
    for (int y = MT; y <= MT + ph; ++y) put(ML + int(std::lround(k / 10.0 * pw)), y, 225, 225, 225);
  const size_t n = natural.size();
  auto steps = [&](const std::vector<double>& h, uint8_t r, uint8_t g, uint8_t b) {
    int prev = MT + ph;
    for (size_t i = 0; i < n; ++i) {
      const int x0 = ML + int(i * size_t(pw) / n), x1 = ML + int((i + 1) * size_t(pw) / n), y = ypix(h[i]);
      for (int yy = std::min(prev, y); yy <= std::max(prev, y); ++yy) put(x0, yy, r, g, b);  // riser
      for (int x = x0; x <= x1; ++x) put(x, y, r, g, b), put(x, y + 1, r, g, b);
      prev = y;
    }
  };
  steps(natural, 30, 80, 200);
  steps(generated, 210, 40, 40);
  for (int x = ML; x <= ML + pw; ++x) put(x, MT + ph, 0, 0, 0);  // axes
  for (int y = MT; y <= MT + ph; ++y) put(ML, y, 0, 0, 0);
  const std::vector<uint8_t> png = encode_png_rgb(W, H, rgb);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    GXL_CHECK(f, "histogram plot: cannot write ", tmp);
    f.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
    GXL_CHECK(f.good(), "histogram plot: write to ", tmp, " failed");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace gxl::app
