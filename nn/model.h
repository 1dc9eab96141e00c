// The GestureXL network (docs/model-spec.md §1-§5): shared feature embedding for both speakers, n_self
// Transformer-XL self-attention layers over the main agent, n_cross cross-attention layers whose keys and
// values come from the interlocutor, and a linear decoder to the pose vector.
//
// Contract:
// - Parameters live in params(), declared in docs/model-spec.md §5 order with §5 names; init(seed) fills them as §5
//   says from one seeded stream, so the same seed gives the same weights on every run.
// - forward() runs one segment of Q frames for B lanes and returns the standardised pose [B, Q, P]. It reads
//   the memory, and then appends this segment's layer inputs to it (detached, truncated to mem_len).
// - Templated on T: float trains and generates, double runs the gradient checks.
#pragma once
#include <string>
#include <vector>

#include "nn/attention.h"
#include "nn/config.h"
#include "nn/embedding.h"
#include "nn/feed_forward.h"
#include "nn/memory.h"

namespace gxl {

// One segment for B lanes. Features are row-major [B, Q, Da] / [B, Q, Dt]; speaker ids are dense indices.
template <class T>
struct SegmentInput {
  int64_t lanes = 0, frames = 0;  // B, Q
  const T* main_audio = nullptr;
  const T* main_text = nullptr;
  const T* inter_audio = nullptr;
  const T* inter_text = nullptr;
  std::vector<int64_t> main_speaker, inter_speaker;  // B each
};

template <class T>
struct SelfAttentionLayer {  // "encoder_layers.{l}": dec_attn (self) then pos_ff
  RelMultiHeadAttn<T> dec_attn;
  FeedForward<T> pos_ff;
};

template <class T>
struct CrossAttentionLayer {  // "decoder_layers.{j}": dec_attn (cross) then pos_ff
  RelMultiHeadAttn<T> dec_attn;
  FeedForward<T> pos_ff;
};

template <class T>
class GestureXL {
 public:
  explicit GestureXL(const ModelConfig& cfg);

  const ModelConfig& config() const { return cfg_; }
  ParamStore<T>& params() { return params_; }
  const ParamStore<T>& params() const { return params_; }
  void init(uint64_t seed);

  // A memory sized for this model: n_self + n_cross slots of mem_len rows.
  Memory<T> make_memory(int64_t lanes) const;

  // [B, Q, P]. Validates the input (shapes, speaker ids) and throws naming the field.
  Var<T> forward(const Context<T>& ctx, const SegmentInput<T>& in, Memory<T>& mem) const;

  // Throws naming the field (prefixed by who) unless in holds one speaker id per lane within range and the
  // features the config asks for.
  void check_input(const SegmentInput<T>& in, const char* who) const;

  // The parts, read by the inference schedules (nn/inference.cpp), which run the same layers in another order.
  // embed: x = Drop(feature_embedding([E[s] | audio | text]))  [B, Q, d]  (docs/model-spec.md §1).
  Var<T> embed(const Context<T>& ctx, const T* audio, const T* text, const std::vector<int64_t>& speaker, int64_t B,
               int64_t Q) const;
  int r_w_bias() const { return r_w_bias_; }  // parameter ids of u, v [H, Dh]
  int r_r_bias() const { return r_r_bias_; }
  const std::vector<SelfAttentionLayer<T>>& encoder_layers() const { return encoder_layers_; }
  const std::vector<CrossAttentionLayer<T>>& decoder_layers() const { return decoder_layers_; }
  const Linear<T>& decoder() const { return decoder_; }

 private:
  ModelConfig cfg_;
  ParamStore<T> params_;
  int r_w_bias_ = -1, r_r_bias_ = -1;
  Embedding<T> speaker_embedding_;
  Linear<T> feature_embedding_;
  std::vector<SelfAttentionLayer<T>> encoder_layers_;
  std::vector<CrossAttentionLayer<T>> decoder_layers_;
  Linear<T> decoder_;
};

}  // namespace gxl
