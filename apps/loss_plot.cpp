#include "apps/loss_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace gxl::app {

namespace {
constexpr int W = 720, H = 420, ML = 50, MR = 20, MT = 20, MB = 40;

struct Raster {
  std::vector<uint8_t> rgb = std::vector<uint8_t>(size_t(W * H * 3), 255);
  void put(int x, int y, uint8_t r, uint8_t g, uint8_t b) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    uint8_t* p = &rgb[size_t((y * W + x) * 3)];
    p[0] = r;
    p[1] = g;
    p[2] = b;
  }
  void line(double x0, double y0, double x1, double y1, uint8_t r, uint8_t g, uint8_t b) {
    const int n = int(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
    for (int i = 0; i <= n; ++i) {
      const double t = double(i) / n;
      put(int(std::lround(x0 + t * (x1 - x0))), int(std::lround(y0 + t * (y1 - y0))), r, g, b);
    }
  }
};

uint32_t crc32(const uint8_t* p, size_t n, uint32_t c = 0xFFFFFFFFu) {
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c;
}

void be32(std::vector<uint8_t>& v, uint32_t x) {
  for (int s = 24; s >= 0; s -= 8) v.push_back(uint8_t(x >> s));
}

void chunk(std::vector<uint8_t>& out, const char* type, const std::vector<uint8_t>& data) {
  be32(out, uint32_t(data.size()));
  std::vector<uint8_t> td(type, type + 4);
  td.insert(td.end(), data.begin(), data.end());
  out.insert(out.end(), td.begin(), td.end());
  be32(out, crc32(td.data(), td.size()) ^ 0xFFFFFFFFu);
}

}  // namespace

std::vector<uint8_t> encode_png_rgb(int W, int H, const std::vector<uint8_t>& rgb) {
  std::vector<uint8_t> raw;  // filter byte 0 per scanline
  for (int y = 0; y < H; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgb.begin() + y * W * 3, rgb.begin() + (y + 1) * W * 3);
  }
  std::vector<uint8_t> z = {0x78, 0x01};  // zlib header, stored blocks
  for (size_t off = 0; off < raw.size(); off += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - off);
    z.push_back(off + n == raw.size() ? 1 : 0);
    z.push_back(uint8_t(n));
    z.push_back(uint8_t(n >> 8));
    z.push_back(uint8_t(~n));
    z.push_back(uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + long(off), raw.begin() + long(off + n));
  }
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  be32(z, (b << 16) | a);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  be32(ihdr, W);
  be32(ihdr, H);
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit RGB
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", {});
  return png;
}

namespace {
std::vector<uint8_t> encode_png(const Raster& r) { return encode_png_rgb(W, H, r.rgb); }
}  // namespace

void write_loss_plot(const std::string& metrics_jsonl, const std::string& png_path) {
  std::ifstream in(metrics_jsonl);
  GXL_CHECK(in.good(), "loss plot: cannot read ", metrics_jsonl);
  std::vector<std::pair<double, double>> tr, va;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line);
    if (j["type"] == "train") tr.push_back({j["step"].get<double>(), j["loss"].get<double>()});
    if (j["type"] == "val" && j["val_loss"].is_number())
      va.push_back({j["step"].get<double>(), j["val_loss"].get<double>()});
  }
  GXL_CHECK(!tr.empty(), "loss plot: no training steps in ", metrics_jsonl);
  // Log-scale y: the loss spans decades (the kinetic term starts large).
  double xmax = 1, lo = INFINITY, hi = -INFINITY;
  for (auto* set : {&tr, &va})
    for (auto& p : *set) {
      xmax = std::max(xmax, p.first);
      if (p.second > 0 && std::isfinite(p.second)) {
        lo = std::min(lo, std::log10(p.second));
        hi = std::max(hi, std::log10(p.second));
      }
    }
  GXL_CHECK(std::isfinite(lo), "loss plot: no positive loss values in ", metrics_jsonl);
  lo = std::floor(lo);
  hi = std::max(std::ceil(hi), lo + 1);
  Raster r;
  auto X = [&](double s) { return ML + (W - ML - MR) * (s / xmax); };
  auto Y = [&](double v) {
    const double l = v > 0 ? std::log10(v) : lo;
    return H - MB - (H - MT - MB) * ((l - lo) / (hi - lo));
  };
  for (double d = lo + 1; d < hi; d += 1)
    r.line(ML, Y(std::pow(10, d)), W - MR, Y(std::pow(10, d)), 215, 215, 215);  // one per decade
  r.line(ML, MT, ML, H - MB, 0, 0, 0);
  r.line(ML, H - MB, W - MR, H - MB, 0, 0, 0);
  for (size_t i = 1; i < tr.size(); ++i)
    r.line(X(tr[i - 1].first), Y(tr[i - 1].second), X(tr[i].first), Y(tr[i].second), 40, 90, 200);
  for (size_t i = 0; i < va.size(); ++i) {
    if (i) r.line(X(va[i - 1].first), Y(va[i - 1].second), X(va[i].first), Y(va[i].second), 210, 40, 40);
    for (int dx = -2; dx <= 2; ++dx)
      for (int dy = -2; dy <= 2; ++dy) r.put(int(X(va[i].first)) + dx, int(Y(va[i].second)) + dy, 210, 40, 40);
  }
  std::vector<uint8_t> png = encode_png(r);
  const std::string tmp = png_path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    GXL_CHECK(f.good(), "loss plot: cannot write ", tmp);
    f.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  }
  std::filesystem::rename(tmp, png_path);
}

}  // namespace gxl::app
