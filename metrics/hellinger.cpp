#include "metrics/hellinger.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace gxl {

double hellinger_distance(const std::vector<double>& p, const std::vector<double>& q) {
  GXL_CHECK(p.size() == q.size() && !p.empty(), "hellinger_distance: histograms of ", p.size(), " and ", q.size(),
            " bins");
  double sp = 0, sq = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    sp += p[i];
    sq += q[i];
  }
  GXL_CHECK(sp > 0 && sq > 0, "hellinger_distance: an empty histogram (no values in range)");
  double bc = 0;
  for (size_t i = 0; i < p.size(); ++i) bc += std::sqrt(p[i] / sp * (q[i] / sq));
  return std::sqrt(std::max(0.0, 1.0 - bc));  // rounding can push bc a hair above 1
}

}  // namespace gxl
