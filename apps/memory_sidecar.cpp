#include "apps/memory_sidecar.h"

#include <cmath>

#include "core/error.h"

namespace gxl::app {

void restore_lane_counts(Memory<float>& mem, const std::vector<float>& counts, const std::string& path) {
  GXL_CHECK(int64_t(counts.size()) == mem.lanes, path, ": memory.count has ", counts.size(), " lanes, expected ",
            mem.lanes);
  // The count sizes the memcpy of every slot update: a value past mem_len overruns the lane's rows.
  for (size_t b = 0; b < counts.size(); ++b) {
    const float c = counts[b];
    GXL_CHECK(std::isfinite(c) && c >= 0 && c <= float(mem.mem_len) && c == std::floor(c), path,
              ": memory.count of lane ", b, " is ", c, ", expected a whole number in 0..", mem.mem_len);
  }
  for (size_t b = 0; b < counts.size(); ++b) mem.count[b] = int64_t(counts[b]);
}

}  // namespace gxl::app
