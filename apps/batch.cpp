#include "apps/batch.h"

#include <cstring>

namespace gxl::app {

SegmentInput<float> Batch::input() const {
  SegmentInput<float> in;
  in.lanes = lanes;
  in.frames = frames;
  in.main_audio = ma.data();
  in.main_text = mt.data();
  in.inter_audio = ia.data();
  in.inter_text = it.data();
  in.main_speaker = main_speaker;
  in.inter_speaker = inter_speaker;
  return in;
}

void assemble_batch(const LanePlan& plan, const TrainingData& data, int64_t step, int64_t Q, Batch& b) {
  const int64_t B = int64_t(plan.files.size()), Da = data.audio_dim, Dt = data.text_dim, P = data.pose_dim;
  b.lanes = B;
  b.frames = Q;
  b.ma.resize(size_t(B * Q * Da));
  b.mt.resize(size_t(B * Q * Dt));
  b.ia.resize(size_t(B * Q * Da));
  b.it.resize(size_t(B * Q * Dt));
  b.target.resize(size_t(B * Q * P));
  b.main_speaker.assign(size_t(B), 0);
  b.inter_speaker.assign(size_t(B), 0);
  b.active.clear();
  b.skeletons.clear();
  b.fingers.clear();
  b.restart.clear();
  for (int64_t l = 0; l < B; ++l) {
    const LanePos pos = lane_position(plan, data.trn, l, step, Q);
    if (pos.new_file || pos.file < 0) b.restart.push_back(l);
    const TrainingSession* s = pos.file >= 0 ? &data.trn[size_t(pos.file)] : nullptr;
    // lane l's rows of dst [B, Q, dim] <- segment pos.seg of src [frames, dim], or zeros
    auto fill = [&](std::vector<float>& dst, const std::vector<float>* src, int64_t dim) {
      float* d = dst.data() + l * Q * dim;
      if (!src)
        std::memset(d, 0, sizeof(float) * size_t(Q * dim));
      else
        std::memcpy(d, src->data() + pos.seg * Q * dim, sizeof(float) * size_t(Q * dim));
    };
    fill(b.ma, s ? &s->ma : nullptr, Da);
    fill(b.mt, s ? &s->mt : nullptr, Dt);
    fill(b.ia, s ? &s->ia : nullptr, Da);
    fill(b.it, s ? &s->it : nullptr, Dt);
    fill(b.target, s ? &s->target : nullptr, P);
    if (s) {
      b.active.push_back(l);
      b.main_speaker[size_t(l)] = s->main_speaker;
      b.inter_speaker[size_t(l)] = s->inter_speaker;
      b.skeletons.push_back(&data.skeletons[size_t(s->main_speaker)]);
      b.fingers.push_back(s->fingers ? 1 : 0);
    }
  }
}

}  // namespace gxl::app
