#include "nn/inference.h"

#include <algorithm>
#include <cstring>

namespace gxl {

namespace {

void check_streams(const StreamFeatures& main, const StreamFeatures& inter) {
  GXL_CHECK(main.frames > 0, "inference: the main agent's stream has no frames");
  GXL_CHECK(inter.frames == main.frames, "inference: interlocutor has ", inter.frames, " frames, main agent ",
            main.frames, "; pad or cut the interlocutor first");
}

}  // namespace

std::vector<float> run_inference(const GestureXL<float>& model, const StreamFeatures& main, const StreamFeatures& inter,
                                 const std::function<void(int64_t, int64_t)>& progress) {
  return run_inference_layerwise(model, main, inter, 24, progress);
}

std::vector<float> run_inference_layerwise(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter, int64_t block_segments,
                                           const std::function<void(int64_t, int64_t)>& progress) {
  check_streams(main, inter);
  SegmentInput<float> in;
  in.lanes = 1;
  in.frames = main.frames;
  in.main_audio = main.audio;
  in.main_text = main.text;
  in.inter_audio = inter.audio;
  in.inter_text = inter.text;
  in.main_speaker = {main.speaker};
  in.inter_speaker = {inter.speaker};
  return model.forward_sequence(in, block_segments, progress);
}

std::vector<float> run_inference_streaming(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter,
                                           const std::function<void(int64_t, int64_t)>& progress) {
  check_streams(main, inter);
  const ModelConfig& c = model.config();
  const int64_t T = main.frames, P = c.pose_dim;
  std::vector<float> out(size_t(T * P));
  // The model is const; forward only reads parameters. ParamStore::var needs a mutable store for the
  // gradient pointer, which no-grad never uses.
  auto& m = const_cast<GestureXL<float>&>(model);
  Memory<float> mem = m.make_memory(1);
  mem.enable_inference_cache(2 * c.hd());  // weights are fixed here: reuse memory k/v and r_net(positions)
  Tape<float> tape;
  NoGradGuard<float> ng(tape);
  Rng rng(0);
  Context<float> ctx{tape, m.params(), rng, false};
  for (int64_t t0 = 0; t0 < T; t0 += c.seg_len) {
    const int64_t Q = std::min(c.seg_len, T - t0);
    SegmentInput<float> in;
    in.lanes = 1;
    in.frames = Q;
    in.main_audio = main.audio + t0 * c.audio_dim;
    in.main_text = main.text + t0 * c.text_dim;
    in.inter_audio = inter.audio + t0 * c.audio_dim;
    in.inter_text = inter.text + t0 * c.text_dim;
    in.main_speaker = {main.speaker};
    in.inter_speaker = {inter.speaker};
    Var<float> y = m.forward(ctx, in, mem);
    std::memcpy(out.data() + t0 * P, y.data(), sizeof(float) * size_t(Q * P));
    tape.clear();
    if (progress) progress(t0 + Q, T);
  }
  return out;
}

}  // namespace gxl
