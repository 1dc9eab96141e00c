#include "nn/model.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "nn/positional.h"

namespace gxl {

template <class T>
GestureXL<T>::GestureXL(const ModelConfig& cfg) : cfg_(cfg) {
  cfg_.validate();
  const int64_t d = cfg.d_model;
  // Declaration order = docs/model-spec.md §5 order = checkpoint order.
  r_w_bias_ = params_.add("r_w_bias", {cfg.n_head, cfg.d_head});
  r_r_bias_ = params_.add("r_r_bias", {cfg.n_head, cfg.d_head});
  speaker_embedding_ = Embedding<T>(params_, "speaker_embedding", cfg.n_speakers, cfg.speaker_dim);
  feature_embedding_ = Linear<T>(params_, "feature_embedding", cfg.input_dim(), d, true);
  for (int64_t l = 0; l < cfg.n_self; ++l) {
    const std::string p = "encoder_layers." + std::to_string(l);
    encoder_layers_.push_back({RelMultiHeadAttn<T>(params_, p + ".dec_attn", RelMultiHeadAttn<T>::kSelf, d, cfg.n_head,
                                                   cfg.d_head, cfg.dropout, cfg.dropatt),
                               FeedForward<T>(params_, p + ".pos_ff", d, cfg.d_inner, cfg.dropout)});
  }
  for (int64_t j = 0; j < cfg.n_cross; ++j) {
    const std::string p = "decoder_layers." + std::to_string(j);
    decoder_layers_.push_back({RelMultiHeadAttn<T>(params_, p + ".dec_attn", RelMultiHeadAttn<T>::kCross, d, cfg.n_head,
                                                   cfg.d_head, cfg.dropout, cfg.dropatt),
                               FeedForward<T>(params_, p + ".pos_ff", d, cfg.d_inner, cfg.dropout)});
  }
  decoder_ = Linear<T>(params_, "decoder", d, cfg.pose_dim, true);
  params_.allocate();
}

// docs/model-spec.md §5: Linear weight and bias U(-1/sqrt(in), 1/sqrt(in)), LayerNorm 1/0, speaker embedding
// N(0, 1), r_w_bias/r_r_bias N(0, 0.02). One stream, parameters in declaration order.
template <class T>
void GestureXL<T>::init(uint64_t seed) {
  Rng rng(seed);
  auto ends_with = [](const std::string& s, const std::string& suf) {
    return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
  };
  for (int i = 0; i < params_.size(); ++i) {
    const auto& e = params_.entry(i);
    T* v = params_.value(i);
    const int64_t n = e.shape.numel();
    if (e.name == "r_w_bias" || e.name == "r_r_bias") {
      for (int64_t k = 0; k < n; ++k) v[k] = T(rng.normal(0, 0.02));
    } else if (e.name == "speaker_embedding.weight") {
      for (int64_t k = 0; k < n; ++k) v[k] = T(rng.normal(0, 1));
    } else if (ends_with(e.name, "layer_norm.weight")) {
      for (int64_t k = 0; k < n; ++k) v[k] = T(1);
    } else if (ends_with(e.name, "layer_norm.bias")) {
      for (int64_t k = 0; k < n; ++k) v[k] = T(0);
    } else {
      // a Linear's weight [out, in] or bias [out]: fan-in from the weight, which precedes its bias
      const int w = ends_with(e.name, ".bias") ? i - 1 : i;
      const double bound = 1.0 / std::sqrt(double(params_.entry(w).shape[1]));
      for (int64_t k = 0; k < n; ++k) v[k] = T(rng.uniform(-bound, bound));
    }
  }
}

template <class T>
Memory<T> GestureXL<T>::make_memory(int64_t lanes) const {
  return Memory<T>(lanes, int(cfg_.n_self + cfg_.n_cross), cfg_.mem_len, cfg_.d_model);
}

// x = Drop(feature_embedding([E[s] | audio | text]))  [B, Q, d]   (docs/model-spec.md §1)
template <class T>
Var<T> GestureXL<T>::embed(const Context<T>& ctx, const T* audio, const T* text, const std::vector<int64_t>& speaker,
                           int64_t B, int64_t Q) const {
  std::vector<Var<T>> parts;
  if (cfg_.speaker_dim > 0) {
    std::vector<int64_t> idx(size_t(B * Q));
    for (int64_t b = 0; b < B; ++b)
      for (int64_t t = 0; t < Q; ++t) idx[size_t(b * Q + t)] = speaker[size_t(b)];
    parts.push_back(reshape(speaker_embedding_(ctx, idx), Shape{B, Q, cfg_.speaker_dim}));
  }
  if (cfg_.audio_dim > 0) parts.push_back(ctx.tape.input({B, Q, cfg_.audio_dim}, audio, false));
  if (cfg_.text_dim > 0) parts.push_back(ctx.tape.input({B, Q, cfg_.text_dim}, text, false));
  Var<T> x = parts.size() == 1 ? parts[0] : concat(parts, 2);
  return dropout(feature_embedding_(ctx, x), cfg_.dropout, ctx.rng, ctx.training);
}

template <class T>
void GestureXL<T>::check_input(const SegmentInput<T>& in, const char* who) const {
  const int64_t B = in.lanes;
  GXL_CHECK(int64_t(in.main_speaker.size()) == B && int64_t(in.inter_speaker.size()) == B, who,
            ": need one main_speaker and one inter_speaker per lane (", B, ")");
  for (int64_t b = 0; b < B; ++b) {
    GXL_CHECK(in.main_speaker[size_t(b)] >= 0 && in.main_speaker[size_t(b)] < cfg_.n_speakers, who, ": main_speaker ",
              in.main_speaker[size_t(b)], " of lane ", b, " outside [0, ", cfg_.n_speakers, ")");
    GXL_CHECK(in.inter_speaker[size_t(b)] >= 0 && in.inter_speaker[size_t(b)] < cfg_.n_speakers, who,
              ": inter_speaker ", in.inter_speaker[size_t(b)], " of lane ", b, " outside [0, ", cfg_.n_speakers, ")");
  }
  GXL_CHECK((cfg_.audio_dim == 0 || (in.main_audio && in.inter_audio)) &&
                (cfg_.text_dim == 0 || (in.main_text && in.inter_text)),
            who, ": missing audio or text features");
}

// docs/model-spec.md §1-§4: both speakers embedded, n_self self layers over the main agent, n_cross cross layers
// whose keys and values come from the interlocutor's stream, the decoder; memory slots get the layer inputs.
template <class T>
Var<T> GestureXL<T>::forward(const Context<T>& ctx, const SegmentInput<T>& in, Memory<T>& mem) const {
  const int64_t B = in.lanes, Q = in.frames;
  GXL_CHECK(B > 0 && Q > 0, "forward: empty segment (lanes ", B, ", frames ", Q, ")");
  GXL_CHECK(mem.lanes == B && mem.d == cfg_.d_model && int64_t(mem.slots.size()) == cfg_.n_self + cfg_.n_cross,
            "forward: memory was made for ", mem.lanes, " lanes, segment has ", B);
  check_input(in, "forward");
  const std::vector<int64_t> first = mem.first_keys();
  Var<T> u = ctx.p(r_w_bias_), v = ctx.p(r_r_bias_);
  Var<T> xm = embed(ctx, in.main_audio, in.main_text, in.main_speaker, B, Q);
  Var<T> xi = embed(ctx, in.inter_audio, in.inter_text, in.inter_speaker, B, Q);
  std::vector<Var<T>> slot_inputs;  // what each memory slot caches: the input it attends over
  Var<T> h = xm;
  for (size_t l = 0; l < encoder_layers_.size(); ++l) {
    slot_inputs.push_back(h);
    Var<T> a = encoder_layers_[l].dec_attn(ctx, h, h, mem.view(ctx.tape, int(l)), u, v, first);
    h = encoder_layers_[l].pos_ff(ctx, a);
  }
  Var<T> c = xi, g = h;
  for (size_t j = 0; j < decoder_layers_.size(); ++j) {
    const int s = int(encoder_layers_.size() + j);
    slot_inputs.push_back(c);
    Var<T> a = decoder_layers_[j].dec_attn(ctx, h, c, mem.view(ctx.tape, s), u, v, first);
    g = decoder_layers_[j].pos_ff(ctx, a);
    c = g;
  }
  Var<T> y = decoder_(ctx, dropout(g, cfg_.dropout, ctx.rng, ctx.training));
  for (size_t s = 0; s < slot_inputs.size(); ++s) mem.push(int(s), slot_inputs[s]);
  mem.advance(Q);
  return y;
}

template class GestureXL<float>;
template class GestureXL<double>;

}  // namespace gxl
