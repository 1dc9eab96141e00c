#include "nn/inference.h"

#include <algorithm>
#include <cstring>

#include "core/parallel.h"
#include "nn/positional.h"

namespace gxl {

namespace {

void check_streams(const StreamFeatures& main, const StreamFeatures& inter) {
  GXL_CHECK(main.frames > 0, "inference: the main agent's stream has no frames");
  GXL_CHECK(inter.frames == main.frames, "inference: interlocutor has ", inter.frames, " frames, main agent ",
            main.frames, "; pad or cut the interlocutor first");
}

SegmentInput<float> whole_sequence(const StreamFeatures& main, const StreamFeatures& inter) {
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
  return in;
}

// The inference cache of one memory slot, carried from one block to the next: the k/v [rows, 2HD] of the last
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
  if (held > 0) std::memcpy(ext, carry.kv.data(), sizeof(T) * size_t(held * W));  // empty carry: no source
  GXL_PARALLEL_FOR(N * W)
  for (int64_t r = 0; r < N; ++r) std::memcpy(ext + (held + r) * W, kv + r * ldkv, sizeof(T) * size_t(W));
  if (carry.rk_keys != K) {  // step 3 depends only on K in eval
    Var<T> r = at.positions(ctx, K);
    carry.rk.assign(r.data(), r.data() + K * HD);
    carry.rk_keys = K;
  }
  Var<T> out = tape.zeros({1, N, HD});
  rel_attention_segments(tape, q, ldq, ext, held, N, b0, seg_len, mem_len, carry.rk.data(), K, u.data(), v.data(),
                         at.n_head, at.d_head, out.data());
  // carry := last mem_len rows of [carry ; block]
  carry.rows = std::min(mem_len, E);
  if (carry.rows > 0) std::memcpy(carry.kv.data(), ext + (E - carry.rows) * W, sizeof(T) * size_t(carry.rows * W));
  return out;
}

// The engine (forward_sequence, nn/inference.h). split_self_qkv: project a self layer's q and its k/v with two
// GEMMs, as forward() does, instead of one [N, 3HD] GEMM; GEMM rounding depends on the output width, so this
// choice moves the last bits of the output. Streaming splits (its blocks are one segment: the fused GEMM saves
// little), layer-wise fuses.
template <class T>
std::vector<T> run_blocks(const GestureXL<T>& model, const SegmentInput<T>& in, int64_t block_segments,
                          bool split_self_qkv, const std::function<void(int64_t, int64_t)>& progress) {
  const ModelConfig& cfg = model.config();
  const int64_t Tn = in.frames;
  GXL_CHECK(in.lanes == 1 && Tn > 0, "forward_sequence: need one lane and at least one frame (lanes ", in.lanes,
            ", frames ", Tn, ")");
  GXL_CHECK(block_segments > 0, "forward_sequence: block_segments must be > 0, got ", block_segments);
  model.check_input(in, "forward_sequence");
  const int64_t d = cfg.d_model, HD = cfg.hd(), P = cfg.pose_dim, Da = cfg.audio_dim, Dt = cfg.text_dim;
  const int64_t block = block_segments * cfg.seg_len;  // a multiple of seg_len: segments as in forward()
  const auto& encoder = model.encoder_layers();
  const auto& decoder = model.decoder_layers();
  // Parameters are only read; ParamStore::var wants a mutable store for the gradient pointer no-grad never uses.
  auto& ps = const_cast<ParamStore<T>&>(model.params());
  Tape<T> tape;
  NoGradGuard<T> ng(tape);
  Rng rng(0);
  Context<T> ctx{tape, ps, rng, false};
  std::vector<SlotCarry<T>> carry(size_t(cfg.n_self + cfg.n_cross));
  for (auto& s : carry) s.kv.assign(size_t(cfg.mem_len * 2 * HD), T(0));
  std::vector<T> out(size_t(Tn * P)), h, c;  // h, c: [N, d] the current self input / cross key-value input
  auto keep = [](std::vector<T>& dst, const Var<T>& x) { dst.assign(x.data(), x.data() + x.numel()); };
  for (int64_t b0 = 0; b0 < Tn; b0 += block) {
    const int64_t N = std::min(block, Tn - b0);
    // Every stage starts from a cleared tape: only one layer's intermediates are alive at a time.
    tape.clear();
    keep(h, model.embed(ctx, Da ? in.main_audio + b0 * Da : nullptr, Dt ? in.main_text + b0 * Dt : nullptr,
                        in.main_speaker, 1, N));
    keep(c, model.embed(ctx, Da ? in.inter_audio + b0 * Da : nullptr, Dt ? in.inter_text + b0 * Dt : nullptr,
                        in.inter_speaker, 1, N));
    for (size_t l = 0; l < encoder.size(); ++l) {
      tape.clear();
      const RelMultiHeadAttn<T>& at = encoder[l].dec_attn;
      Var<T> x = tape.input({1, N, d}, h.data(), false);
      const T *q, *kv;  // [N, HD] at stride ldq, [N, 2HD] at stride ldkv
      int64_t ldq, ldkv;
      if (split_self_qkv) {  // rows 0..HD-1 of qkv_net make q, rows HD..3HD-1 make k, v: two GEMMs
        T* w = ps.value(at.qkv_net.weight);
        q = linear(x, tape.param(w, nullptr, {HD, d}), Var<T>{}).data();
        kv = linear(x, tape.param(w + HD * d, nullptr, {2 * HD, d}), Var<T>{}).data();
        ldq = HD;
        ldkv = 2 * HD;
      } else {  // [1, N, 3HD]: q | k | v in one GEMM
        q = linear(x, ctx.p(at.qkv_net.weight), Var<T>{}).data();
        kv = q + HD;
        ldq = ldkv = 3 * HD;
      }
      Var<T> o = block_attention(ctx, at, ctx.p(model.r_w_bias()), ctx.p(model.r_r_bias()), q, ldq, kv, ldkv, N, b0,
                                 cfg.seg_len, cfg.mem_len, carry[l]);
      keep(h, encoder[l].pos_ff(ctx, at.residual_norm(ctx, x, o)));
    }
    for (size_t j = 0; j < decoder.size(); ++j) {
      tape.clear();
      const RelMultiHeadAttn<T>& at = decoder[j].dec_attn;
      Var<T> z = tape.input({1, N, d}, h.data(), false);  // h_enc: queries and residual of every cross layer
      Var<T> cj = tape.input({1, N, d}, c.data(), false);
      Var<T> q = at.q_net(ctx, z);     // [1, N, HD]
      Var<T> kv = at.kv_net(ctx, cj);  // [1, N, 2HD]
      Var<T> o = block_attention(ctx, at, ctx.p(model.r_w_bias()), ctx.p(model.r_r_bias()), q.data(), HD, kv.data(),
                                 2 * HD, N, b0, cfg.seg_len, cfg.mem_len, carry[encoder.size() + j]);
      keep(c, decoder[j].pos_ff(ctx, at.residual_norm(ctx, z, o)));
    }
    tape.clear();
    Var<T> g = tape.input({1, N, d}, (decoder.empty() ? h : c).data(), false);
    Var<T> y = model.decoder()(ctx, g);  // [1, N, P]
    std::memcpy(out.data() + b0 * P, y.data(), sizeof(T) * size_t(N * P));
    if (progress) progress(b0 + N, Tn);
  }
  return out;
}

}  // namespace

template <class T>
std::vector<T> forward_sequence(const GestureXL<T>& model, const SegmentInput<T>& in, int64_t block_segments,
                                const std::function<void(int64_t, int64_t)>& progress) {
  return run_blocks(model, in, block_segments, false, progress);
}

std::vector<float> run_inference(const GestureXL<float>& model, const StreamFeatures& main, const StreamFeatures& inter,
                                 const std::function<void(int64_t, int64_t)>& progress) {
  return run_inference_layerwise(model, main, inter, 24, progress);
}

std::vector<float> run_inference_layerwise(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter, int64_t block_segments,
                                           const std::function<void(int64_t, int64_t)>& progress) {
  return forward_sequence(model, whole_sequence(main, inter), block_segments, progress);
}

std::vector<float> run_inference_streaming(const GestureXL<float>& model, const StreamFeatures& main,
                                           const StreamFeatures& inter,
                                           const std::function<void(int64_t, int64_t)>& progress) {
  return run_blocks(model, whole_sequence(main, inter), 1, true, progress);
}

template std::vector<float> forward_sequence(const GestureXL<float>&, const SegmentInput<float>&, int64_t,
                                             const std::function<void(int64_t, int64_t)>&);
template std::vector<double> forward_sequence(const GestureXL<double>&, const SegmentInput<double>&, int64_t,
                                              const std::function<void(int64_t, int64_t)>&);

}  // namespace gxl
