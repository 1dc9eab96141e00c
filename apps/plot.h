// Plots as PNG, drawn with Cairo: a line plot (axes, ticks with numbers, axis titles, legend, log y when the data
// spans more than two decades) and a histogram comparison (two overlaid histograms on shared bins, e.g. natural
// against generated). Plain data in, no training types, so any command can plot.
// Contract: the PNG is written atomically (core/atomic_file.h: a unique temp file in the same folder, then rename);
// non-finite values are skipped (and, on a log axis, values <= 0); an empty plot or a failed write throws gxl::Error
// naming the file.
#pragma once
#include <string>
#include <vector>

typedef struct _cairo_surface cairo_surface_t;

namespace gxl::app {

// A Cairo image surface encoded as PNG bytes in memory (for AtomicFile); throws naming `who` on failure.
std::string png_bytes(cairo_surface_t* surface, const char* who);

struct Rgb {
  double r = 0, g = 0, b = 0;  // 0..1
};

struct Series {
  std::string label;  // legend entry ("" = not in the legend)
  std::vector<double> x, y;
  Rgb color{0.16, 0.35, 0.78};
  bool line = true;      // joined by a line
  bool markers = false;  // a dot per point
};

enum class YScale { Auto, Linear, Log };

struct LinePlot {
  std::string title, x_title, y_title;
  std::vector<Series> series;
  YScale y_scale = YScale::Auto;  // Auto: log when max / min of the positive values exceeds 100
  int width = 800, height = 480;
};

struct HistogramPlot {
  std::string title, x_title, y_title = "density";
  std::vector<double> a, b;  // the two samples
  std::string a_label = "natural", b_label = "generated";
  Rgb a_color{0.16, 0.35, 0.78}, b_color{0.85, 0.33, 0.10};
  int bins = 40;  // shared bins over the pooled range
  int width = 800, height = 480;
};

struct Tick {
  double value;
  std::string text;
};
// About `target` round ticks (1, 2 or 5 times a power of ten) within [lo, hi].
std::vector<Tick> linear_ticks(double lo, double hi, int target = 6);
// One tick per decade within [lo, hi] (lo > 0).
std::vector<Tick> log_ticks(double lo, double hi);
// Whether YScale::Auto picks a log axis for these values.
bool wants_log_scale(const std::vector<double>& y);

void write_line_plot(const LinePlot& p, const std::string& png_path);
void write_histogram_plot(const HistogramPlot& p, const std::string& png_path);

}  // namespace gxl::app
