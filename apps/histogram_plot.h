// Two binned histograms on one PNG (evaluate's speed and acceleration plots): natural (blue) and generated
// (orange) as step lines of the share of values per bin, with axes, ticks, titles and a legend (apps/plot.h,
// Cairo). The bins are metrics/kinematics.h's: equal width from 0. Written atomically.
#pragma once
#include <string>
#include <vector>

namespace gxl::app {

// natural and generated: counts per bin of `bin_width` starting at 0; x_title names the quantity and unit.
void write_histogram_png(const std::string& path, const std::string& title, const std::string& x_title,
                         double bin_width, const std::vector<double>& natural, const std::vector<double>& generated);

}  // namespace gxl::app
