#include "apps/histogram_plot.h"

#include "apps/plot.h"
#include "core/error.h"

namespace gxl::app {

namespace {
// A histogram as a step line: each bin's share at both of its edges, so the line draws the bars' tops.
Series steps(const std::string& label, Rgb color, double bin_width, const std::vector<double>& counts) {
  double total = 0;
  for (double c : counts) total += c;
  Series s{label, {}, {}, color, true, false};
  for (size_t i = 0; i < counts.size(); ++i) {
    const double share = total > 0 ? counts[i] / total : 0;
    s.x.push_back(double(i) * bin_width);
    s.y.push_back(share);
    s.x.push_back(double(i + 1) * bin_width);
    s.y.push_back(share);
  }
  return s;
}
}  // namespace

void write_histogram_png(const std::string& path, const std::string& title, const std::string& x_title,
                         double bin_width, const std::vector<double>& natural, const std::vector<double>& generated) {
  GXL_CHECK(!natural.empty() && natural.size() == generated.size(), "histogram plot ", path, ": ", natural.size(),
            " and ", generated.size(), " bins");
  LinePlot p;
  p.title = title;
  p.x_title = x_title;
  p.y_title = "share of values per bin";
  p.y_scale = YScale::Linear;
  p.series.push_back(steps("natural", {0.16, 0.35, 0.78}, bin_width, natural));
  p.series.push_back(steps("generated", {0.85, 0.33, 0.10}, bin_width, generated));
  write_line_plot(p, path);
}

}  // namespace gxl::app
