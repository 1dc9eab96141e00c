// Two histograms on one PNG (evaluate's speed and acceleration plots): natural (blue) and generated (red) as
// step lines of log10(1 + count) over the bins, a grey line per decade of counts and per 10% of the x range,
// no text (the file name says what it shows; the JSON has the numbers). Written atomically with the loss
// plot's PNG encoder. The interface is kept small so a Cairo renderer can replace it.
#pragma once
#include <string>
#include <vector>

namespace gxl::app {

void write_histogram_png(const std::string& path, const std::vector<double>& natural,
                         const std::vector<double>& generated);

}  // namespace gxl::app
