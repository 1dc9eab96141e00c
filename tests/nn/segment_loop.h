// Test oracle shared by the inference tests: forward() segment by segment from empty memory, with a plain
// memory (no inference cache), over one lane. `whole` describes the full sequence (lanes = 1, frames = T).
#pragma once
#include <algorithm>
#include <vector>

#include "nn/model.h"

namespace gxl::testing {

template <class T>
std::vector<T> segment_loop(const GestureXL<T>& model, const SegmentInput<T>& whole) {
  auto& m = const_cast<GestureXL<T>&>(model);  // forward only reads the parameters
  const ModelConfig& c = m.config();
  Memory<T> mem = m.make_memory(1);
  Tape<T> tape;
  NoGradGuard<T> ng(tape);
  Rng rng(0);
  Context<T> ctx{tape, m.params(), rng, false};
  std::vector<T> out;
  for (int64_t t0 = 0; t0 < whole.frames; t0 += c.seg_len) {
    const int64_t Q = std::min(c.seg_len, whole.frames - t0);
    SegmentInput<T> in{1,
                       Q,
                       whole.main_audio + t0 * c.audio_dim,
                       whole.main_text + t0 * c.text_dim,
                       whole.inter_audio + t0 * c.audio_dim,
                       whole.inter_text + t0 * c.text_dim,
                       whole.main_speaker,
                       whole.inter_speaker};
    Var<T> y = m.forward(ctx, in, mem);
    out.insert(out.end(), y.data(), y.data() + Q * c.pose_dim);
    tape.clear();
  }
  return out;
}

}  // namespace gxl::testing
