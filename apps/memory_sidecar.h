// Lane-memory sidecar of a mid-epoch checkpoint (train --resume): validation of what the file claims.
// Contract: restore_lane_counts accepts only finite whole numbers in 0..mem_len per lane and otherwise
// throws gxl::Error naming the file, the field and the lane, before anything is changed.
#pragma once
#include <string>
#include <vector>

#include "nn/memory.h"

namespace gxl::app {

// mem.count[b] = counts[b] for every lane, after checking each value.
void restore_lane_counts(Memory<float>& mem, const std::vector<float>& counts, const std::string& path);

}  // namespace gxl::app
