#include "apps/plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "core/atomic_file.h"
#include "core/error.h"

namespace gxl::app {

std::string png_bytes(cairo_surface_t* surface, const char* who) {
  std::string out;
  auto sink = [](void* closure, const unsigned char* data, unsigned int n) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), n);
    return CAIRO_STATUS_SUCCESS;
  };
  const cairo_status_t st = cairo_surface_write_to_png_stream(surface, sink, &out);
  GXL_CHECK(st == CAIRO_STATUS_SUCCESS, who, ": cannot encode PNG: ", cairo_status_to_string(st));
  return out;
}

namespace {
constexpr double kLeft = 84, kRight = 24, kTop = 44, kBottom = 62;

std::string number(double v, int decimals) {
  char buf[64];
  if (v != 0 && (std::fabs(v) >= 1e6 || std::fabs(v) < 1e-4))
    std::snprintf(buf, sizeof buf, "%.3g", v);
  else
    std::snprintf(buf, sizeof buf, "%.*f", std::max(decimals, 0), v);
  std::string s = buf;
  return s == "-0" ? "0" : s;
}

struct Frame {            // the plot area and its data ranges
  double x0, y0, x1, y1;  // pixels: left, top, right, bottom
  double xlo, xhi, ylo, yhi;
  bool log_y = false;
  double px(double x) const { return x0 + (x1 - x0) * (x - xlo) / (xhi - xlo); }
  double py(double y) const {
    const double v = log_y ? std::log10(y) : y;
    return y1 - (y1 - y0) * (v - ylo) / (yhi - ylo);
  }
};

struct Canvas {
  cairo_surface_t* surface;
  cairo_t* cr;
  Canvas(int w, int h) {
    surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cr = cairo_create(surface);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  }
  ~Canvas() {
    cairo_destroy(cr);
    cairo_surface_destroy(surface);
  }
  // Text anchored at (x, y): ax, ay in {0, 0.5, 1} pick left/centre/right and top/middle/bottom.
  void text(const std::string& s, double x, double y, double size, double ax, double ay, double angle = 0) {
    cairo_save(cr);
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s.c_str(), &e);
    cairo_translate(cr, x, y);
    cairo_rotate(cr, angle);
    cairo_move_to(cr, -e.x_bearing - ax * e.width, -e.y_bearing - ay * e.height);
    cairo_show_text(cr, s.c_str());
    cairo_restore(cr);
  }
  void save(const std::string& path) {
    cairo_surface_flush(surface);
    write_file_atomic(path, png_bytes(surface, "plot"), "plot");
  }
};

// Axes box, grid, ticks with numbers, axis titles and the title.
void draw_axes(Canvas& c, const Frame& f, const std::vector<Tick>& xt, const std::vector<Tick>& yt,
               const std::string& title, const std::string& xtitle, const std::string& ytitle) {
  cairo_t* cr = c.cr;
  cairo_set_line_width(cr, 1);
  cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
  for (const auto& t : xt) {
    cairo_move_to(cr, std::round(f.px(t.value)) + 0.5, f.y0);
    cairo_line_to(cr, std::round(f.px(t.value)) + 0.5, f.y1);
  }
  for (const auto& t : yt) {
    const double y = std::round(f.log_y ? f.py(t.value) : f.py(t.value)) + 0.5;
    cairo_move_to(cr, f.x0, y);
    cairo_line_to(cr, f.x1, y);
  }
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, f.x0 + 0.5, f.y0 + 0.5, f.x1 - f.x0, f.y1 - f.y0);
  cairo_stroke(cr);
  for (const auto& t : xt) {
    const double x = std::round(f.px(t.value)) + 0.5;
    cairo_move_to(cr, x, f.y1);
    cairo_line_to(cr, x, f.y1 + 5);
    c.text(t.text, x, f.y1 + 8, 12, 0.5, 0);
  }
  for (const auto& t : yt) {
    const double y = std::round(f.py(t.value)) + 0.5;
    cairo_move_to(cr, f.x0 - 5, y);
    cairo_line_to(cr, f.x0, y);
    c.text(t.text, f.x0 - 8, y, 12, 1, 0.5);
  }
  cairo_stroke(cr);
  c.text(xtitle, 0.5 * (f.x0 + f.x1), f.y1 + 30, 14, 0.5, 0);
  c.text(ytitle, 18, 0.5 * (f.y0 + f.y1), 14, 0.5, 0, -M_PI / 2);
  c.text(title, 0.5 * (f.x0 + f.x1), 14, 15, 0.5, 0);
}

struct LegendEntry {
  std::string label;
  Rgb color;
  bool line, markers, box;
};

void draw_legend(Canvas& c, const Frame& f, const std::vector<LegendEntry>& es) {
  if (es.empty()) return;
  cairo_t* cr = c.cr;
  cairo_set_font_size(cr, 12);
  double w = 0;
  for (const auto& e : es) {
    cairo_text_extents_t ex;
    cairo_text_extents(cr, e.label.c_str(), &ex);
    w = std::max(w, ex.x_advance);
  }
  const double bw = w + 48, bh = 20.0 * double(es.size()) + 10, bx = f.x1 - bw - 10, by = f.y0 + 10;
  cairo_rectangle(cr, bx, by, bw, bh);
  cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  for (size_t i = 0; i < es.size(); ++i) {
    const auto& e = es[i];
    const double y = by + 15 + 20.0 * double(i);
    cairo_set_source_rgb(cr, e.color.r, e.color.g, e.color.b);
    if (e.box) {
      cairo_rectangle(cr, bx + 8, y - 6, 24, 12);
      cairo_fill(cr);
    }
    if (e.line) {
      cairo_set_line_width(cr, 2);
      cairo_move_to(cr, bx + 8, y);
      cairo_line_to(cr, bx + 32, y);
      cairo_stroke(cr);
    }
    if (e.markers) {
      cairo_arc(cr, bx + 20, y, 3.5, 0, 2 * M_PI);
      cairo_fill(cr);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    c.text(e.label, bx + 40, y, 12, 0, 0.5);
  }
}
}  // namespace

std::vector<Tick> linear_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) hi = lo + 1;
  const double raw = (hi - lo) / std::max(target, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  double step = p;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) {
      step = m * p;
      break;
    }
  const int decimals = int(std::max(0.0, -std::floor(std::log10(step) + 1e-9)));
  std::vector<Tick> t;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + 1e-9 * step; k += 1)
    t.push_back({std::fabs(k) < 0.5 ? 0.0 : k * step, number(std::fabs(k) < 0.5 ? 0.0 : k * step, decimals)});
  return t;
}

std::vector<Tick> log_ticks(double lo, double hi) {
  std::vector<Tick> t;
  for (int k = int(std::ceil(std::log10(lo) - 1e-9)); k <= int(std::floor(std::log10(hi) + 1e-9)); ++k) {
    char buf[32];
    if (k >= -3 && k <= 4)
      std::snprintf(buf, sizeof buf, "%.*f", std::max(0, -k), std::pow(10.0, k));
    else
      std::snprintf(buf, sizeof buf, "1e%d", k);
    t.push_back({std::pow(10.0, k), buf});
  }
  return t;
}

bool wants_log_scale(const std::vector<double>& y) {
  double lo = INFINITY, hi = 0;
  for (double v : y)
    if (std::isfinite(v) && v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
  return std::isfinite(lo) && hi / lo > 100.0;
}

void write_line_plot(const LinePlot& p, const std::string& png_path) {
  std::vector<double> ally;
  double xlo = INFINITY, xhi = -INFINITY;
  for (const auto& s : p.series) {
    GXL_CHECK(s.x.size() == s.y.size(), "plot ", png_path, ": series '", s.label, "' has ", s.x.size(), " x and ",
              s.y.size(), " y values");
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        xlo = std::min(xlo, s.x[i]);
        xhi = std::max(xhi, s.x[i]);
        ally.push_back(s.y[i]);
      }
  }
  GXL_CHECK(!ally.empty(), "plot ", png_path, ": no finite points");
  const bool log_y = p.y_scale == YScale::Log || (p.y_scale == YScale::Auto && wants_log_scale(ally));
  double ylo = INFINITY, yhi = -INFINITY;
  for (double v : ally)
    if (!log_y || v > 0) ylo = std::min(ylo, v), yhi = std::max(yhi, v);
  GXL_CHECK(std::isfinite(ylo), "plot ", png_path, ": no positive values for a log axis");
  if (xhi <= xlo) xhi = xlo + 1;
  Frame f{kLeft, kTop, double(p.width) - kRight, double(p.height) - kBottom, xlo, xhi, 0, 1, log_y};
  std::vector<Tick> yt;
  if (log_y) {
    f.ylo = std::floor(std::log10(ylo));
    f.yhi = std::max(std::ceil(std::log10(yhi)), f.ylo + 1);
    yt = log_ticks(std::pow(10.0, f.ylo), std::pow(10.0, f.yhi));
  } else {
    const double pad = yhi > ylo ? 0.05 * (yhi - ylo) : std::max(std::fabs(ylo) * 0.1, 1.0);
    f.ylo = ylo - pad;
    f.yhi = yhi + pad;
    yt = linear_ticks(f.ylo, f.yhi);
  }
  Canvas c(p.width, p.height);
  draw_axes(c, f, linear_ticks(xlo, xhi), yt, p.title, p.x_title, p.y_title + (log_y ? " (log scale)" : ""));
  cairo_t* cr = c.cr;
  cairo_save(cr);
  cairo_rectangle(cr, f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0);
  cairo_clip(cr);
  std::vector<LegendEntry> legend;
  for (const auto& s : p.series) {
    cairo_set_source_rgb(cr, s.color.r, s.color.g, s.color.b);
    cairo_set_line_width(cr, 1.6);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    bool open = false;
    for (size_t i = 0; i < s.x.size(); ++i) {
      const bool ok = std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!log_y || s.y[i] > 0);
      if (!ok) {
        open = false;
        continue;
      }
      if (s.line) {
        if (open)
          cairo_line_to(cr, f.px(s.x[i]), f.py(s.y[i]));
        else
          cairo_move_to(cr, f.px(s.x[i]), f.py(s.y[i]));
        open = true;
      }
    }
    if (s.line) cairo_stroke(cr);
    if (s.markers)
      for (size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!log_y || s.y[i] > 0)) {
          cairo_arc(cr, f.px(s.x[i]), f.py(s.y[i]), 3.5, 0, 2 * M_PI);
          cairo_fill(cr);
        }
    if (!s.label.empty()) legend.push_back({s.label, s.color, s.line, s.markers, false});
  }
  cairo_restore(cr);
  draw_legend(c, f, legend);
  c.save(png_path);
}

void write_histogram_plot(const HistogramPlot& p, const std::string& png_path) {
  GXL_CHECK(p.bins > 0, "plot ", png_path, ": bins must be positive, got ", p.bins);
  double lo = INFINITY, hi = -INFINITY;
  for (const auto* v : {&p.a, &p.b})
    for (double x : *v)
      if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
  GXL_CHECK(std::isfinite(lo), "plot ", png_path, ": no finite values in either sample");
  if (hi <= lo) hi = lo + 1;
  const double w = (hi - lo) / p.bins;
  auto density = [&](const std::vector<double>& v) {
    std::vector<double> h(size_t(p.bins), 0.0);
    double n = 0;
    for (double x : v)
      if (std::isfinite(x)) {
        h[size_t(std::min(p.bins - 1, int((x - lo) / w)))] += 1;
        n += 1;
      }
    for (auto& c : h) c = n > 0 ? c / (n * w) : 0;
    return h;
  };
  const std::vector<double> ha = density(p.a), hb = density(p.b);
  double top = 0;
  for (size_t i = 0; i < ha.size(); ++i) top = std::max({top, ha[i], hb[i]});
  Frame f{kLeft, kTop, double(p.width) - kRight, double(p.height) - kBottom, lo, hi, 0, top > 0 ? top * 1.08 : 1};
  Canvas c(p.width, p.height);
  draw_axes(c, f, linear_ticks(lo, hi), linear_ticks(0, f.yhi), p.title, p.x_title, p.y_title);
  cairo_t* cr = c.cr;
  for (int k = 0; k < 2; ++k) {
    const auto& h = k ? hb : ha;
    const Rgb col = k ? p.b_color : p.a_color;
    for (int i = 0; i < p.bins; ++i) {
      if (h[size_t(i)] <= 0) continue;
      const double x0 = f.px(lo + i * w), x1 = f.px(lo + (i + 1) * w), y = f.py(h[size_t(i)]);
      cairo_rectangle(cr, x0, y, x1 - x0, f.y1 - y);
      cairo_set_source_rgba(cr, col.r, col.g, col.b, 0.45);
      cairo_fill_preserve(cr);
      cairo_set_source_rgb(cr, col.r, col.g, col.b);
      cairo_set_line_width(cr, 1);
      cairo_stroke(cr);
    }
  }
  draw_legend(c, f,
              {{p.a_label + " (n=" + std::to_string(p.a.size()) + ")", p.a_color, false, false, true},
               {p.b_label + " (n=" + std::to_string(p.b.size()) + ")", p.b_color, false, false, true}});
  c.save(png_path);
}

}  // namespace gxl::app
