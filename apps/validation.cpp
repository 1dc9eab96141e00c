#include "apps/validation.h"

#include <cmath>

namespace gxl::app {

double validation_loss(const GestureXL<float>& model, const TrainingData& data, const FkLossWeights& w) {
  const ModelConfig& c = model.config();
  const int64_t Q = c.seg_len, P = c.pose_dim;
  // forward only reads the parameters; ParamStore::var wants a mutable store for the gradient pointer, which
  // no-grad never uses
  auto& m = const_cast<GestureXL<float>&>(model);
  double sum = 0;
  int64_t n = 0;
  Tape<float> tape;
  NoGradGuard<float> ng(tape);
  Rng rng(0);
  Context<float> ctx{tape, m.params(), rng, false};
  for (const auto& s : data.val) {
    Memory<float> mem = m.make_memory(1);
    const std::vector<const Skeleton*> skel = {&data.skeletons[size_t(s.main_speaker)]};
    for (int64_t t0 = 0; t0 + Q <= s.frames; t0 += Q) {
      SegmentInput<float> in;
      in.lanes = 1;
      in.frames = Q;
      in.main_audio = s.ma.data() + t0 * c.audio_dim;
      in.main_text = s.mt.data() + t0 * c.text_dim;
      in.inter_audio = s.ia.data() + t0 * c.audio_dim;
      in.inter_text = s.it.data() + t0 * c.text_dim;
      in.main_speaker = {s.main_speaker};
      in.inter_speaker = {s.inter_speaker};
      Var<float> y = m.forward(ctx, in, mem);
      Var<float> target = tape.input({1, Q, P}, s.target.data() + t0 * P, false);
      sum += fk_loss(y, target, data.pose_stats, skel, w, {uint8_t(s.fingers)}).total.item();
      ++n;
      tape.clear();
    }
  }
  return n ? sum / double(n) : std::nan("");
}

}  // namespace gxl::app
