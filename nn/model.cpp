#include "nn/model.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/parallel.h"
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
Var<T> GestureXL<T>::forward(const Context<T>& ctx, const SegmentInput<T>& in, Memory<T>& mem) const {
  const int64_t B = in.lanes, Q = in.frames;
  GXL_CHECK(B > 0 && Q > 0, "forward: empty segment (lanes ", B, ", frames ", Q, ")");
  GXL_CHECK(mem.lanes == B && mem.d == cfg_.d_model && int64_t(mem.slots.size()) == cfg_.n_self + cfg_.n_cross,
            "forward: memory was made for ", mem.lanes, " lanes, segment has ", B);
  GXL_CHECK(int64_t(in.main_speaker.size()) == B && int64_t(in.inter_speaker.size()) == B,
            "forward: need one main_speaker and one inter_speaker per lane (", B, ")");
  for (int64_t b = 0; b < B; ++b) {
    GXL_CHECK(in.main_speaker[size_t(b)] >= 0 && in.main_speaker[size_t(b)] < cfg_.n_speakers, "forward: main_speaker ",
              in.main_speaker[size_t(b)], " of lane ", b, " outside [0, ", cfg_.n_speakers, ")");
    GXL_CHECK(in.inter_speaker[size_t(b)] >= 0 && in.inter_speaker[size_t(b)] < cfg_.n_speakers,
              "forward: inter_speaker ", in.inter_speaker[size_t(b)], " of lane ", b, " outside [0, ", cfg_.n_speakers,
              ")");
  }
  GXL_CHECK((cfg_.audio_dim == 0 || (in.main_audio && in.inter_audio)) &&
                (cfg_.text_dim == 0 || (in.main_text && in.inter_text)),
            "forward: missing audio or text features");
  const std::vector<int64_t> first = mem.first_keys();
  Var<T> u = ctx.p(r_w_bias_), v = ctx.p(r_r_bias_);
  Var<T> xm = embed(ctx, in.main_audio, in.main_text, in.main_speaker, B, Q);
  Var<T> xi = embed(ctx, in.inter_audio, in.inter_text, in.inter_speaker, B, Q);

  // Streaming inference with Memory::enable_inference_cache: memory k/v and r_net(positions) come from the cache.
  const bool cached = mem.kv_width > 0 && !ctx.training && !ctx.tape.grad_enabled();
  GXL_CHECK(!cached || mem.kv_width == 2 * cfg_.hd(), "forward: memory inference cache has width ", mem.kv_width,
            ", expected 2 * n_head * d_head = ", 2 * cfg_.hd());
  std::vector<AttnCache<T>> caches(cached ? mem.slots.size() : 0);
  auto cache_for = [&](int s) -> AttnCache<T>* {
    if (!cached) return nullptr;
    AttnCache<T>& a = caches[size_t(s)];
    a.mem_kv = mem.kv_view(ctx.tape, s);
    const int64_t K = Q + mem.held();
    if (mem.rk_keys[size_t(s)] == K) a.rk = ctx.tape.input({K, cfg_.hd()}, mem.rk[size_t(s)].data(), false);
    return &a;
  };
  std::vector<Var<T>> slot_inputs;  // what each memory slot caches: the input it attends over
  Var<T> h = xm;
  for (size_t l = 0; l < encoder_layers_.size(); ++l) {
    slot_inputs.push_back(h);
    Var<T> a = encoder_layers_[l].dec_attn(ctx, h, h, mem.view(ctx.tape, int(l)), u, v, first, cache_for(int(l)));
    h = encoder_layers_[l].pos_ff(ctx, a);
  }
  Var<T> c = xi, g = h;
  for (size_t j = 0; j < decoder_layers_.size(); ++j) {
    const int s = int(encoder_layers_.size() + j);
    slot_inputs.push_back(c);
    Var<T> a = decoder_layers_[j].dec_attn(ctx, h, c, mem.view(ctx.tape, s), u, v, first, cache_for(s));
    g = decoder_layers_[j].pos_ff(ctx, a);
    c = g;
  }
  Var<T> y = decoder_(ctx, dropout(g, cfg_.dropout, ctx.rng, ctx.training));
  for (size_t s = 0; s < slot_inputs.size(); ++s) {
    if (cached) {
      const AttnCache<T>& a = caches[s];
      mem.push(int(s), slot_inputs[s], a.new_kv.data());
      const int64_t K = a.rk.shape()[0];
      if (mem.rk_keys[s] != K) {
        mem.rk[s].assign(a.rk.data(), a.rk.data() + K * cfg_.hd());
        mem.rk_keys[s] = K;
      }
    } else {
      mem.push(int(s), slot_inputs[s]);
    }
  }
  mem.advance(Q);
  return y;
}

namespace {

// What forward_sequence carries per memory slot from one block to the next: the k/v [rows, 2HD] of the last
// mem_len rows of the slot's input (oldest first), and r_net(positions) [K, HD] for the last key length K.
template <class T>
struct SlotCarry {
  std::vector<T> kv;
  int64_t rows = 0;
  std::vector<T> rk;
  int64_t rk_keys = 0;
};

// Attention of every segment of one block (docs/model-spec.md §2 steps 4-6 with the memory of §4), each exactly as
// forward() computes it: the k/v of the carried rows and the block's rows are laid out contiguously, so each
// segment's memory is the rows just before it (rel_attention_segments, nn/attention.h).
//   q   [N, HD] at row stride ldq: the block's queries;  kv [N, 2HD] at row stride ldkv: its keys then values
//   carry: k/v of the rows just before the block; on return, of the last mem_len rows up to the block's end.
// Returns o [1, N, HD].
template <class T>
Var<T> block_attention(const Context<T>& ctx, const RelMultiHeadAttn<T>& at, const Var<T>& u, const Var<T>& v,
                       const T* q, int64_t ldq, const T* kv, int64_t ldkv, int64_t N, int64_t b0, int64_t seg_len,
                       int64_t mem_len, SlotCarry<T>& carry) {
  Tape<T>& tape = ctx.tape;
  const int64_t HD = at.n_head * at.d_head, W = 2 * HD;
  const int64_t Qc = std::min(seg_len, N), G = (N + Qc - 1) / Qc;
  const int64_t K = std::min(mem_len, b0 + (G - 1) * Qc) + Qc;  // the longest key window in the block
  // [carry ; block] k/v  [E, 2HD]
  const int64_t held = carry.rows, E = held + N;
  T* ext = tape.alloc(E * W);
  std::memcpy(ext, carry.kv.data(), sizeof(T) * size_t(held * W));
  GXL_PARALLEL_FOR(N * W)
  for (int64_t r = 0; r < N; ++r) std::memcpy(ext + (held + r) * W, kv + r * ldkv, sizeof(T) * size_t(W));
  if (carry.rk_keys != K) {  // r_net(positions) depends only on K in eval
    Var<T> r = at.r_net(ctx, relative_positions(tape, K, at.d));
    carry.rk.assign(r.data(), r.data() + K * HD);
    carry.rk_keys = K;
  }
  Var<T> out = tape.zeros({1, N, HD});
  rel_attention_segments(tape, q, ldq, ext, held, N, b0, seg_len, mem_len, carry.rk.data(), K, u.data(), v.data(),
                         at.n_head, at.d_head, out.data());
  // carry := last mem_len rows of [carry ; block]
  carry.rows = std::min(mem_len, E);
  std::memcpy(carry.kv.data(), ext + (E - carry.rows) * W, sizeof(T) * size_t(carry.rows * W));
  return out;
}

}  // namespace

template <class T>
std::vector<T> GestureXL<T>::forward_sequence(const SegmentInput<T>& in, int64_t block_segments,
                                              const std::function<void(int64_t, int64_t)>& progress) const {
  const int64_t Tn = in.frames;
  GXL_CHECK(in.lanes == 1 && Tn > 0, "forward_sequence: need one lane and at least one frame (lanes ", in.lanes,
            ", frames ", Tn, ")");
  GXL_CHECK(block_segments > 0, "forward_sequence: block_segments must be > 0, got ", block_segments);
  GXL_CHECK(in.main_speaker.size() == 1 && in.inter_speaker.size() == 1,
            "forward_sequence: need one main_speaker and one inter_speaker");
  GXL_CHECK(in.main_speaker[0] >= 0 && in.main_speaker[0] < cfg_.n_speakers, "forward_sequence: main_speaker ",
            in.main_speaker[0], " outside [0, ", cfg_.n_speakers, ")");
  GXL_CHECK(in.inter_speaker[0] >= 0 && in.inter_speaker[0] < cfg_.n_speakers, "forward_sequence: inter_speaker ",
            in.inter_speaker[0], " outside [0, ", cfg_.n_speakers, ")");
  GXL_CHECK((cfg_.audio_dim == 0 || (in.main_audio && in.inter_audio)) &&
                (cfg_.text_dim == 0 || (in.main_text && in.inter_text)),
            "forward_sequence: missing audio or text features");
  const int64_t d = cfg_.d_model, HD = cfg_.hd(), P = cfg_.pose_dim, Da = cfg_.audio_dim, Dt = cfg_.text_dim;
  const int64_t block = block_segments * cfg_.seg_len;  // a multiple of seg_len: segments as in forward()
  // Parameters are only read; ParamStore::var wants a mutable store for the gradient pointer no-grad never uses.
  auto& ps = const_cast<ParamStore<T>&>(params_);
  Tape<T> tape;
  NoGradGuard<T> ng(tape);
  Rng rng(0);
  Context<T> ctx{tape, ps, rng, false};
  std::vector<SlotCarry<T>> carry(size_t(cfg_.n_self + cfg_.n_cross));
  for (auto& s : carry) s.kv.assign(size_t(cfg_.mem_len * 2 * HD), T(0));
  std::vector<T> out(size_t(Tn * P)), h, c;  // h, c: [N, d] the current self input / cross key-value input
  auto keep = [](std::vector<T>& dst, const Var<T>& x) { dst.assign(x.data(), x.data() + x.numel()); };
  for (int64_t b0 = 0; b0 < Tn; b0 += block) {
    const int64_t N = std::min(block, Tn - b0);
    // Every stage starts from a cleared tape: only one layer's intermediates are alive at a time.
    tape.clear();
    keep(h, embed(ctx, Da ? in.main_audio + b0 * Da : nullptr, Dt ? in.main_text + b0 * Dt : nullptr, in.main_speaker,
                  1, N));
    keep(c, embed(ctx, Da ? in.inter_audio + b0 * Da : nullptr, Dt ? in.inter_text + b0 * Dt : nullptr,
                  in.inter_speaker, 1, N));
    for (size_t l = 0; l < encoder_layers_.size(); ++l) {
      tape.clear();
      const RelMultiHeadAttn<T>& at = encoder_layers_[l].dec_attn;
      Var<T> x = tape.input({1, N, d}, h.data(), false);
      Var<T> qkv = linear(x, ctx.p(at.qkv_net.weight), Var<T>{});  // [1, N, 3HD]: q | k | v
      Var<T> o = block_attention(ctx, at, ctx.p(r_w_bias_), ctx.p(r_r_bias_), qkv.data(), 3 * HD, qkv.data() + HD,
                                 3 * HD, N, b0, cfg_.seg_len, cfg_.mem_len, carry[l]);
      keep(h, encoder_layers_[l].pos_ff(ctx, at.norm(ctx, add(x, at.o_net(ctx, o)))));
    }
    for (size_t j = 0; j < decoder_layers_.size(); ++j) {
      tape.clear();
      const RelMultiHeadAttn<T>& at = decoder_layers_[j].dec_attn;
      Var<T> z = tape.input({1, N, d}, h.data(), false);  // h_enc: queries and residual of every cross layer
      Var<T> cj = tape.input({1, N, d}, c.data(), false);
      Var<T> q = at.q_net(ctx, z);     // [1, N, HD]
      Var<T> kv = at.kv_net(ctx, cj);  // [1, N, 2HD]
      Var<T> o = block_attention(ctx, at, ctx.p(r_w_bias_), ctx.p(r_r_bias_), q.data(), HD, kv.data(), 2 * HD, N, b0,
                                 cfg_.seg_len, cfg_.mem_len, carry[encoder_layers_.size() + j]);
      keep(c, decoder_layers_[j].pos_ff(ctx, at.norm(ctx, add(z, at.o_net(ctx, o)))));
    }
    tape.clear();
    Var<T> g = tape.input({1, N, d}, (decoder_layers_.empty() ? h : c).data(), false);
    Var<T> y = decoder_(ctx, g);  // [1, N, P]
    std::memcpy(out.data() + b0 * P, y.data(), sizeof(T) * size_t(N * P));
    if (progress) progress(b0 + N, Tn);
  }
  return out;
}

template class GestureXL<float>;
template class GestureXL<double>;

}  // namespace gxl
