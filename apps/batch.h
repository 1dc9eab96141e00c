// Batch: one training step's segment of every lane, gathered from the lane plan (apps/lane_plan.h).
// Contract:
// - assemble_batch fills `b` for step `step` of the epoch: lane l's rows [l Q, (l+1) Q) hold segment
//   lane_position(plan, ..., l, step).seg of its file; an idle lane holds zeros and speaker 0.
// - active lists the lanes with a file, ascending; skeletons[i] is the main speaker's skeleton of lane
//   active[i], fingers[i] its metadata finger flag. Only active lanes enter the loss.
// - restart lists the lanes whose memory must be emptied before the step: those starting a file and the idle
//   ones, so no segment or memory ever mixes two files.
// - The buffers are reused from call to call: no allocation once the sizes are set.
#pragma once
#include <cstdint>
#include <vector>

#include "apps/lane_plan.h"
#include "apps/training_data.h"
#include "nn/model.h"

namespace gxl::app {

struct Batch {
  int64_t lanes = 0, frames = 0;                     // B, Q
  std::vector<float> ma, mt, ia, it, target;         // [B, Q, D] each, target standardised
  std::vector<int64_t> main_speaker, inter_speaker;  // [B]
  std::vector<int64_t> active;
  std::vector<const Skeleton*> skeletons;  // per active lane
  std::vector<uint8_t> fingers;            // per active lane: 1 if its fingers were captured
  std::vector<int64_t> restart;

  SegmentInput<float> input() const;  // views of the buffers
};

void assemble_batch(const LanePlan& plan, const TrainingData& data, int64_t step, int64_t Q, Batch& b);

}  // namespace gxl::app
