// Cairo plots: tick choice, the log-scale rule, and PNGs read back (size, series colours, axes drawn).
#include <cairo.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "apps/loss_plot.h"
#include "apps/plot.h"
#include "tests/apps/test_cli_util.h"

using namespace gxl::app;

namespace {
struct Png {
  cairo_surface_t* s;
  explicit Png(const std::string& path) : s(cairo_image_surface_create_from_png(path.c_str())) {}
  ~Png() { cairo_surface_destroy(s); }
  bool ok() const { return cairo_surface_status(s) == CAIRO_STATUS_SUCCESS; }
  int w() const { return cairo_image_surface_get_width(s); }
  int h() const { return cairo_image_surface_get_height(s); }
  // Pixels within `tol` (0..255 per channel) of the colour.
  int count(double r, double g, double b, int tol = 40) const {
    const unsigned char* d = cairo_image_surface_get_data(s);
    const int stride = cairo_image_surface_get_stride(s);
    int n = 0;
    for (int y = 0; y < h(); ++y)
      for (int x = 0; x < w(); ++x) {
        const unsigned char* p = d + y * stride + 4 * x;  // BGRA / BGRx, native endian (little here)
        n += std::abs(p[2] - int(r * 255)) <= tol && std::abs(p[1] - int(g * 255)) <= tol &&
             std::abs(p[0] - int(b * 255)) <= tol;
      }
    return n;
  }
};
}  // namespace

TEST_CASE("plot: linear ticks are round and cover the range") {
  auto t = linear_ticks(0, 1000, 6);
  REQUIRE(t.size() >= 4);
  CHECK(t.front().value == Approx(0));
  CHECK(t.back().value == Approx(1000));
  CHECK(t[1].value - t[0].value == Approx(200));
  CHECK(t[1].text == "200");
  auto s = linear_ticks(0.013, 0.047, 4);
  for (const auto& k : s) CHECK((k.value >= 0.013 - 1e-12 && k.value <= 0.047 + 1e-12));
  CHECK(s[0].text == "0.02");
  CHECK(linear_ticks(-0.001, 0.19, 4)[0].text == "0.00");  // never "-0.00"
  auto l = log_ticks(1e-3, 10);
  REQUIRE(l.size() == 5);
  CHECK(l[0].text == "0.001");
  CHECK(l[4].text == "10");
  CHECK(log_ticks(1e-7, 1e-5)[0].text == "1e-7");
}

TEST_CASE("plot: log scale when the positive values span more than two decades") {
  CHECK_FALSE(wants_log_scale({1.0, 50.0, 99.0}));
  CHECK(wants_log_scale({0.01, 0.5, 2.0}));
  CHECK_FALSE(wants_log_scale({-5.0, 0.0, 1.0}));
}

TEST_CASE("plot: line plot and histogram PNGs hold their series") {
  TempDir dir("plot");
  LinePlot p;
  p.title = "t";
  p.x_title = "step";
  p.y_title = "L";
  Series a{"a", {}, {}, {0.9, 0.1, 0.1}, true, false};
  for (int i = 0; i <= 100; ++i) {
    a.x.push_back(i);
    a.y.push_back(std::exp(-0.05 * i) * 10);
  }
  p.series.push_back(a);
  const std::string png = dir.path + "/line.png";
  write_line_plot(p, png);
  Png img(png);
  REQUIRE(img.ok());
  CHECK(img.w() == 800);
  CHECK(img.h() == 480);
  CHECK(img.count(0.9, 0.1, 0.1) > 300);  // the curve
  CHECK(img.count(0, 0, 0, 10) > 1500);   // axes box, ticks and text
  CHECK_FALSE(std::filesystem::exists(png + ".tmp"));

  HistogramPlot h;
  h.x_title = "speed";
  for (int i = 0; i < 1000; ++i) {
    h.a.push_back(std::sin(i * 0.37));
    h.b.push_back(0.5 * std::cos(i * 0.11));
  }
  h.a_color = {0.0, 0.0, 1.0};
  h.b_color = {0.0, 0.8, 0.0};
  const std::string hp = dir.path + "/hist.png";
  write_histogram_plot(h, hp);
  Png hi(hp);
  REQUIRE(hi.ok());
  CHECK(hi.count(0.0, 0.0, 1.0, 10) > 100);  // bar outlines of each sample
  CHECK(hi.count(0.0, 0.8, 0.0, 10) > 100);
  CHECK_THROWS_WITH(write_histogram_plot(HistogramPlot{}, hp), Catch::Contains("no finite values"));
}

TEST_CASE("plot: loss.png from metrics.jsonl") {
  TempDir dir("lossplot");
  const std::string m = dir.path + "/metrics.jsonl";
  {
    std::ofstream f(m);
    for (int s = 1; s <= 200; ++s) f << "{\"type\":\"train\",\"step\":" << s << ",\"loss\":" << 50.0 / s << "}\n";
    for (int s = 50; s <= 200; s += 50)
      f << "{\"type\":\"val\",\"step\":" << s << ",\"val_loss\":" << 60.0 / s << "}\n";
  }
  write_loss_plot(m, dir.path + "/loss.png");
  Png img(dir.path + "/loss.png");
  REQUIRE(img.ok());
  CHECK(img.count(0.16, 0.35, 0.78, 20) > 200);  // training line
  CHECK(img.count(0.82, 0.16, 0.16, 20) > 60);   // validation dots
  std::ofstream(m, std::ios::app) << "{broken\n";
  CHECK_THROWS_WITH(write_loss_plot(m, dir.path + "/loss.png"), Catch::Contains("metrics.jsonl:205"));
}
