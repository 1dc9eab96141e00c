// Inference: run a trained network over whole sequences, segment by segment from empty memory, in eval
// mode and under no-grad (model-spec §8). Memory carries context across segments; the last segment may be
// shorter than seg_len. Cost is linear in the sequence length.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "nn/model.h"

namespace gxl {

// One speaker's per-frame features: audio [frames, Da] and text [frames, Dt], row-major.
struct StreamFeatures {
  const float* audio = nullptr;
  const float* text = nullptr;
  int64_t frames = 0;
  int64_t speaker = 0;  // dense index
};

// Both streams must have the same number of frames (the caller pads or cuts the interlocutor).
// Returns the standardised network output [frames, pose_dim]. progress(done, total) after each segment.
std::vector<float> run_inference(const GestureXL<float>& model, const StreamFeatures& main, const StreamFeatures& inter,
                                 const std::function<void(int64_t, int64_t)>& progress = {});

}  // namespace gxl
