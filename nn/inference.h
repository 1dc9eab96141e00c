// Inference: run a trained network over whole sequences from empty memory, in eval mode and under no-grad
// (docs/model-spec.md §8). The last segment may be shorter than seg_len. Cost is linear in the sequence length.
//
// Two schedules, same result up to float rounding:
// - layer-wise (run_inference, run_inference_layerwise): the whole input is known, so the network runs layer
//   by layer over blocks of many segments (GestureXL::forward_sequence): one large GEMM per projection and
//   attention of all segments of a block in one call. The offline path (generate from a WAV).
// - streaming (run_inference_streaming): segment by segment with a memory carried across segments
//   (GestureXL::forward), as a live system would run it; the test oracle of the layer-wise path.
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
// Returns the standardised network output [frames, pose_dim]. progress(done, total) as frames complete.
// Layer-wise schedule with the default block.
std::vector<float> run_inference(const GestureXL<float>& model, const StreamFeatures& main, const StreamFeatures& inter,
                                 const std::function<void(int64_t, int64_t)>& progress = {});

// Layer-wise schedule over blocks of block_segments segments (memory grows with the block, not with T).
std::vector<float> run_inference_layerwise(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter, int64_t block_segments,
                                           const std::function<void(int64_t, int64_t)>& progress = {});

// Segment-by-segment schedule (memory and its inference cache carried across segments); progress after each.
std::vector<float> run_inference_streaming(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter,
                                           const std::function<void(int64_t, int64_t)>& progress = {});

}  // namespace gxl
