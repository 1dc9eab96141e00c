// Lane plan: which files each of the batch's lanes walks through in an epoch (docs/model-spec.md §8).
// Contract:
// - plan_epoch deals the sessions to `lanes` lanes from a shuffle seeded by (seed, epoch) only, each file to
//   the lane with the fewest segments so far (longest queue last). Sessions shorter than one segment of Q
//   frames are left out; frames after a file's last full segment are never trained on.
// - Segment k of a file covers frames [k Q, (k+1) Q). A lane walks its files in order; steps = the longest
//   lane, and a lane whose files are done idles until the epoch ends.
#pragma once
#include <cstdint>
#include <vector>

#include "apps/training_data.h"

namespace gxl::app {

struct LanePlan {
  std::vector<std::vector<int>> files;  // per lane, session indices in walking order
  int64_t steps = 0;                    // steps in the epoch
};

LanePlan plan_epoch(const std::vector<TrainingSession>& sessions, int64_t lanes, int64_t Q, uint64_t seed,
                    int64_t epoch);

// Where a lane is at a step of the epoch.
struct LanePos {
  int file = -1;  // session index, -1 = idle
  int64_t seg = 0;
  bool new_file = false;  // first segment of a file: the lane's memory must be empty
};

LanePos lane_position(const LanePlan& p, const std::vector<TrainingSession>& sessions, int64_t lane, int64_t step,
                      int64_t Q);

}  // namespace gxl::app
