// Inference: run a trained network over whole sequences from empty memory, in eval mode and under no-grad
// (docs/model-spec.md §8). The last segment may be shorter than seg_len. Cost is linear in the sequence length.
//
// One engine, two schedules, both the same result (up to float rounding) as GestureXL::forward() run segment by
// segment from empty memory (the test oracle, tests/nn/segment_loop.h):
// - layer-wise (run_inference, run_inference_layerwise): the whole input is known, so the network runs layer
//   by layer over blocks of many segments: one large GEMM per projection and attention of all segments of a
//   block in one call. The offline path (generate from a WAV).
// - streaming (run_inference_streaming): blocks of one segment, so every segment passes all layers before the
//   next is read, as a live system would run it.
// Between blocks each layer carries the k/v of its last mem_len input rows and its r_net(positions) table (the
// inference cache; weights are fixed), so no row is projected twice.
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

// Segment-by-segment schedule (the per-layer k/v cache carried across segments); progress after each segment.
std::vector<float> run_inference_streaming(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter,
                                           const std::function<void(int64_t, int64_t)>& progress = {});

// The engine behind all three, for any scalar (double for the tests). in.lanes must be 1 and in.frames the
// whole sequence T. Returns the standardised pose [T, P]. Exact because every memory slot caches its layer's
// INPUT (docs/model-spec.md §4): layer l's output for a segment depends only on layer l's input over the segment
// and the mem_len rows before it. The sequence is cut into blocks of block_segments segments; per block and
// layer: one projection GEMM over all the block's rows, attention of every segment over its key window (the k/v
// of the previous mem_len rows carried from the last block), then o_net, LN and FF over all rows. Memory use is
// bounded by the block, not by T. progress(done, T) after each block.
template <class T>
std::vector<T> forward_sequence(const GestureXL<T>& model, const SegmentInput<T>& in, int64_t block_segments = 24,
                                const std::function<void(int64_t, int64_t)>& progress = {});

}  // namespace gxl
