// Relative multi-head attention of Transformer-XL with segment memory (docs/model-spec.md §2), for self- and
// cross-attention, as one fused op plus the module that wraps it in its projections and post-LN.
//
// Letters: B lanes, Q queries (current segment), M = memory rows held (the batch maximum), K = M + Q keys,
// H heads, Dh head width, HD = H*Dh, d = d_model.
//
// Lanes may hold different amounts of memory (a lane that just started a file has none). Memory rows are
// right-aligned: lane b's own memory is rows [M - M_b, M) and first_key[b] = M - M_b. Query i of lane b sees
// keys j with first_key[b] <= j <= M + i, which is exactly what the lane would see alone; distances
// (M + i - j) are the same as alone too, so each lane's result does not depend on the others.
#pragma once
#include <string>
#include <vector>

#include "nn/layer_norm.h"
#include "nn/linear.h"

namespace gxl {

// The fused attention core.
//   q  [B, Q, HD]     queries of the current segment
//   kv [B, K, 2HD]    keys (columns 0..HD-1) then values (HD..2HD-1) of [memory ; current]
//   rk [K, HD]        r_net(positions): row r encodes distance K-1-r
//   u, v [H, Dh]      r_w_bias, r_r_bias
// S_ij = ((q_i + u).k_j + (q_i + v).rk_{j+Q-1-i}) / sqrt(Dh), -inf outside the visible range,
// A = softmax_j(S), dropatt on A, o_i = sum_j A_ij v_j. Returns o [B, Q, HD] (heads concatenated).
// The positional term is indexed directly (rk row j+Q-1-i); no rel_shift buffer is built.
template <class T>
Var<T> rel_attention(const Var<T>& q, const Var<T>& kv, const Var<T>& rk, const Var<T>& u, const Var<T>& v,
                     const std::vector<int64_t>& first_key, int64_t n_head, double dropatt, Rng& rng, bool training);

// The same computation from primitive ops only (slow): the test oracle for rel_attention.
template <class T>
Var<T> rel_attention_composite(const Var<T>& q, const Var<T>& kv, const Var<T>& rk, const Var<T>& u, const Var<T>& v,
                               const std::vector<int64_t>& first_key, int64_t n_head);

// Inference-only kernel (no tape node, no gradient): steps 4-6 for a run of consecutive segments of one lane, read
// from one contiguous key/value buffer, so that each segment's memory is just the rows before it.
//   q   [N, HD] at row stride ldq: the run's queries; segment g = rows [g*Q, min(N, (g+1)*Q)), Q = min(seg_len, N)
//   kv  [held + N, 2HD] contiguous: keys | values; rows [0, held) come before the run
//   b0  frames before the run: segment g holds M_g = min(mem_len, b0 + g*Q) memory rows (M_0 <= held)
//   rk  [K, HD] r_net(positions), row r = distance K-1-r, K >= max M_g + Q (a segment uses the last M_g + n rows)
//   u, v [H, Dh];  o [N, HD] written.
// Each (segment, head) runs the same per-head routine as rel_attention's forward, so segment g's output equals
// rel_attention on that segment with its memory (tests/nn/test_inference_layerwise.cpp).
template <class T>
void rel_attention_segments(Tape<T>& scratch, const T* q, int64_t ldq, const T* kv, int64_t held, int64_t N, int64_t b0,
                            int64_t seg_len, int64_t mem_len, const T* rk, int64_t K, const T* u, const T* v,
                            int64_t n_head, int64_t d_head, T* o);

// One attention sub-layer with its residual and post-LN:  out = LN(z + Drop(o_net(Attn(z, [mem ; c])))).
// Self (kind = kSelf): qkv_net Linear(d, 3HD) without bias, q from z = c (memory rows get no query).
// Cross (kind = kCross): q_net Linear(d, HD) on z, kv_net Linear(d, 2HD) on [mem ; c].
// Both: r_net Linear(d, HD), o_net Linear(HD, d), no biases; layer_norm. Names are "<name>.qkv_net" etc.
template <class T>
struct RelMultiHeadAttn {
  enum Kind { kSelf, kCross };
  Kind kind = kSelf;
  int64_t d = 0, n_head = 0, d_head = 0;
  double dropout = 0, dropatt = 0;
  Linear<T> qkv_net, q_net, kv_net, r_net, o_net;
  LayerNorm<T> norm;

  RelMultiHeadAttn() = default;
  RelMultiHeadAttn(ParamStore<T>& ps, const std::string& name, Kind kind, int64_t d_model, int64_t n_head,
                   int64_t d_head, double dropout, double dropatt);

  // z [B, Q, d] queries and residual; c [B, Q, d] key/value input; mem [B, M, d] or an invalid Var (M = 0);
  // u, v the shared biases [H, Dh]. Returns [B, Q, d]. Steps 1-6 of docs/model-spec.md §2.
  Var<T> operator()(const Context<T>& ctx, const Var<T>& z, const Var<T>& c, const Var<T>& mem, const Var<T>& u,
                    const Var<T>& v, const std::vector<int64_t>& first_key) const;

  // The two ends of the sub-layer, also used by the inference schedules (nn/inference.cpp):
  // step 3, r_net(Drop(positions)) [K, HD] for distances K-1 .. 0 (in eval a function of K only) ...
  Var<T> positions(const Context<T>& ctx, int64_t K) const;
  // ... and LN(z + Drop(o_net(o))) [B, Q, d] from the attention output o [B, Q, HD].
  Var<T> residual_norm(const Context<T>& ctx, const Var<T>& z, const Var<T>& o) const;
};

}  // namespace gxl
