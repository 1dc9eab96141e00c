// Relative multi-head attention (docs/model-spec.md §2). Read next to the spec: steps 1-6 are marked.
#include "nn/attention.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/gemm.h"
#include "core/vec_math.h"
#include "nn/positional.h"

namespace gxl {

namespace {

struct AttnDims {
  int64_t B, Q, K, M, H, Dh, HD;
};

// What rel_attention's backward needs from its forward (the tape's typed saved state).
template <class T>
struct RelAttnState {
  AttnDims a;
  T scale;                           // 1 / sqrt(Dh)
  const int64_t* first;              // first visible key per lane [B]
  const T* rowmax;                   // per (lane, head, query row) [B, H, Q]: max of the scores ...
  const T* rowinv;                   // ... and 1 / sum of their exponentials, so backward rebuilds P
  double dropatt;                    // 0 = none
  uint64_t drop_seed, drop_counter;  // the Rng position the dropatt mask was drawn from
};

// Per-thread scratch of the training kernel, carved from the tape's arena before a parallel region.
template <class T>
struct Scratch {
  T *qu, *qv, *bd, *g, *dqu, *dqv, *p;
};

int64_t scratch_per_thread(const AttnDims& a) { return 4 * a.Q * a.Dh + 3 * a.Q * a.K; }

template <class T>
Scratch<T> scratch_for(T* base, int thread, const AttnDims& a) {
  T* p = base + thread * scratch_per_thread(a);
  return {p,
          p + a.Q * a.Dh,
          p + 2 * a.Q * a.Dh,
          p + 2 * a.Q * a.Dh + a.Q * a.K,
          p + 2 * a.Q * a.Dh + 2 * a.Q * a.K,
          p + 3 * a.Q * a.Dh + 2 * a.Q * a.K,
          p + 4 * a.Q * a.Dh + 2 * a.Q * a.K};
}

// One query row of steps 4-5. On entry s[j] is the content term AC_j and bd[j] the position term already aligned
// to key j; on return s [len] holds the row of P: softmax of (s + bd) * scale over the visible keys [lo, hi], 0
// elsewhere. The forward stores the row's max and 1/sum in mx, inv; the backward passes them back (stats_given)
// and gets the same P bit for bit.
template <class T>
void softmax_row(T* s, const T* bd, int64_t lo, int64_t hi, int64_t len, T scale, T& mx, T& inv, bool stats_given) {
  T m = -std::numeric_limits<T>::infinity();
#pragma omp simd reduction(max : m)
  for (int64_t j = lo; j <= hi; ++j) {
    s[j] = (s[j] + bd[j]) * scale;
    m = s[j] > m ? s[j] : m;
  }
  if (stats_given) m = mx;
  const T z = exp_shift_sum(s + lo, hi - lo + 1, m);  // core/vec_math.h: vectorised to the last element
  const T r = stats_given ? inv : T(1) / z;
  for (int64_t j = 0; j < lo; ++j) s[j] = 0;
#pragma omp simd
  for (int64_t j = lo; j <= hi; ++j) s[j] *= r;
  for (int64_t j = hi + 1; j < len; ++j) s[j] = 0;
  if (!stats_given) {
    mx = m;
    inv = r;
  }
}

// One head of one lane (training) or of one segment (inference): the operands of steps 4-6.
//   n queries, w keys of which the first m are memory; query i sees keys [lo, m + i] (never empty)
//   k [w, Dh] at row stride ldk: keys; the values are at k + HD (same stride)
//   rk [w, Dh] at row stride HD: the table rows of distances w-1 .. 0, row r = distance w-1-r
template <class T>
struct HeadOperands {
  int64_t n, w, m, lo, Dh, HD;
  const T* k;
  int64_t ldk;
  const T* rk;
};

// qu = q_i + u, qv = q_i + v: [n, Dh] each (step 4's content and position query); q [n, Dh] at row stride ldq.
template <class T>
void biased_queries(const HeadOperands<T>& h, const T* q, int64_t ldq, const T* u, const T* v, T* qu, T* qv) {
  for (int64_t i = 0; i < h.n; ++i)
    for (int64_t e = 0; e < h.Dh; ++e) {
      const T x = q[i * ldq + e];
      qu[i * h.Dh + e] = x + u[e];
      qv[i * h.Dh + e] = x + v[e];
    }
}

// Steps 4-5 of one head: P [n, w] = softmax_j(S) over the visible keys, 0 elsewhere, with
// S_ij = ((q+u).k_j + (q+v).rk_{j+n-1-i}) * scale. qu, qv the biased queries, bd [n, w] scratch.
// Forward (stats_given = false) stores each row's max and 1/sum in mx, inv [n]; backward passes them back in and
// gets the same P bit for bit (same gemm calls, same expressions), so P need not be kept between the two.
template <class T>
void attention_probs(const HeadOperands<T>& h, const T* qu, const T* qv, T scale, T* bd, T* P, T* mx, T* inv,
                     bool stats_given) {
  // step 4: AC = (q + u) K^T and BD_raw = (q + v) rk^T, both [n, w]
  gemm<T>(false, true, h.n, h.w, h.Dh, 1, qu, h.Dh, h.k, h.ldk, 0, P, h.w);
  gemm<T>(false, true, h.n, h.w, h.Dh, 1, qv, h.Dh, h.rk, h.HD, 0, bd, h.w);
  // steps 4-5 per query row; key j <-> BD_raw column j+n-1-i (distance m+i-j), visible keys [lo, m+i]
  for (int64_t i = 0; i < h.n; ++i)
    softmax_row(P + i * h.w, bd + i * h.w + (h.n - 1 - i), h.lo, h.m + i, h.w, scale, mx[i], inv[i], stats_given);
}

// The dropatt scale of element x of the [B, H, Q, K] mask: drawn from the stream position saved at the forward.
template <class T>
T dropatt_scale(const DropMask& mask, int64_t x, T keep) {
  return mask.keep(uint64_t(x)) ? keep : T(0);
}

// Steps 4-6 of one head, the routine both kernels call: o [n, Dh] at row stride HD = A V, A = P (* dropatt
// mask elements x0 .. x0 + n w - 1 if drop is given). q [n, Dh] at stride ldq; u, v [Dh] this head's biases.
// Scratch: qu, qv [n, Dh], bd and P [n, w]; mx, inv [n] receive the row statistics.
template <class T>
void attend_head(const HeadOperands<T>& h, const T* q, int64_t ldq, const T* u, const T* v, T scale, T* qu, T* qv,
                 T* bd, T* P, T* mx, T* inv, const DropMask* drop, int64_t x0, T keep, T* o) {
  biased_queries(h, q, ldq, u, v, qu, qv);
  attention_probs(h, qu, qv, scale, bd, P, mx, inv, false);
  // step 6: o = A V
  const T* A = P;
  if (drop) {  // A = P * mask, built in bd (free after the softmax)
    for (int64_t x = 0; x < h.n * h.w; ++x) bd[x] = P[x] * dropatt_scale(*drop, x0 + x, keep);
    A = bd;
  }
  gemm<T>(false, false, h.n, h.Dh, h.w, 1, A, h.w, h.k + h.HD, h.ldk, 0, o, h.HD);
}

// Lane b, head h of the training op: all K keys of the lane, first visible key first[b].
template <class T>
HeadOperands<T> lane_head(const AttnDims& a, const int64_t* first, const T* kv, const T* rk, int64_t b, int64_t h) {
  return {a.Q, a.K, a.M, first[b], a.Dh, a.HD, kv + b * a.K * 2 * a.HD + h * a.Dh, 2 * a.HD, rk + h * a.Dh};
}

// Backward, from RelAttnState: P is recomputed from the saved row statistics, the dropatt mask from the saved
// stream position. With A = P * drop (the probabilities actually used):
//   dA = dO V^T,  dV += A^T dO,  dP = dA * drop,  dS = P * (dP - rowsum(P * dP)),  G = dS / sqrt(Dh)
//   content:  d(q+u) = G K,      dK += G^T (q+u)
//   position: dBD[i, j+Q-1-i] = G[i, j] on the visible range (each (i, m) pair comes from one j), then
//             d(q+v) = dBD rk,   drk += dBD^T (q+v)
//   dq = d(q+u) + d(q+v);  du_h += sum_i d(q+u)_i;  dv_h += sum_i d(q+v)_i  (summed over lanes).
// Parallel over heads: drk, du and dv of head h are written by one thread only.
template <class T>
void rel_attention_backward(Tape<T>& t, Node<T>& n) {
  const RelAttnState<T>& st = Tape<T>::template saved<RelAttnState<T>>(n);
  const AttnDims& a = st.a;
  const T scale = st.scale;
  const int64_t* first = st.first;
  const double patt = st.dropatt;
  Rng drop_base(st.drop_seed);
  drop_base.counter = st.drop_counter;
  const DropMask drop_rng(drop_base, patt);
  const T keep = patt > 0 ? T(1.0 / (1.0 - patt)) : T(1);
  Node<T>& Nq = t.node(n.in[0]);
  Node<T>& Nkv = t.node(n.in[1]);
  Node<T>& Nrk = t.node(n.in[2]);
  Node<T>& Nu = t.node(n.in[3]);
  Node<T>& Nv = t.node(n.in[4]);
  const T *q = Nq.val, *kv = Nkv.val, *rk = Nrk.val, *u = Nu.val, *v = Nv.val, *dO = n.grad;
  T* dq = Nq.requires_grad ? t.grad_of(n.in[0]) : nullptr;
  T* dkv = Nkv.requires_grad ? t.grad_of(n.in[1]) : nullptr;
  T* drk = Nrk.requires_grad ? t.grad_of(n.in[2]) : nullptr;
  T* du = Nu.requires_grad ? t.grad_of(n.in[3]) : nullptr;
  T* dv = Nv.requires_grad ? t.grad_of(n.in[4]) : nullptr;
  const int nt = omp_get_max_threads();
  T* base = t.alloc(int64_t(nt) * scratch_per_thread(a));
  const int64_t ldkv = 2 * a.HD;
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t h = 0; h < a.H; ++h) {
    Scratch<T> s = scratch_for(base, omp_get_thread_num(), a);
    for (int64_t b = 0; b < a.B; ++b) {
      const int64_t bh = b * a.H + h, x0 = bh * a.Q * a.K;  // x0: this (b, h)'s offset in the dropatt stream
      const HeadOperands<T> op = lane_head(a, first, kv, rk, b, h);
      const T* kb = op.k;
      const T* vb = kb + a.HD;
      const T* dOb = dO + b * a.Q * a.HD + h * a.Dh;
      // P [Q, K] again, from the saved row statistics
      biased_queries(op, q + b * a.Q * a.HD + h * a.Dh, a.HD, u + h * a.Dh, v + h * a.Dh, s.qu, s.qv);
      attention_probs(op, s.qu, s.qv, scale, s.bd, s.p, const_cast<T*>(st.rowmax + bh * a.Q),
                      const_cast<T*>(st.rowinv + bh * a.Q), true);
      const T* Pbh = s.p;
      // dA = dO V^T  [Q, K]
      gemm<T>(false, true, a.Q, a.K, a.Dh, 1, dOb, a.HD, vb, ldkv, 0, s.g, a.K);
      // dV += A^T dO  [K, Dh]
      if (dkv) {
        const T* A = Pbh;
        if (patt > 0) {  // A = P * drop, built in s.bd (free until the position term)
          for (int64_t x = 0; x < a.Q * a.K; ++x) s.bd[x] = Pbh[x] * dropatt_scale(drop_rng, x0 + x, keep);
          A = s.bd;
        }
        gemm<T>(true, false, a.K, a.Dh, a.Q, 1, A, a.K, dOb, a.HD, 1, dkv + b * a.K * ldkv + a.HD + h * a.Dh, ldkv);
      }
      // G = P * (dP - rowsum(P dP)) * scale, in place over s.g
      for (int64_t i = 0; i < a.Q; ++i) {
        T* gi = s.g + i * a.K;
        const T* pi = Pbh + i * a.K;
        if (patt > 0)
          for (int64_t j = 0; j < a.K; ++j) gi[j] *= dropatt_scale(drop_rng, x0 + i * a.K + j, keep);
        // P = 0 off the visible keys [lo, hi], so G is too
        const int64_t lo = first[b], hi = a.M + i;
        T dot = 0;
#pragma omp simd reduction(+ : dot)
        for (int64_t j = lo; j <= hi; ++j) dot += pi[j] * gi[j];
        for (int64_t j = 0; j < lo; ++j) gi[j] = 0;
#pragma omp simd
        for (int64_t j = lo; j <= hi; ++j) gi[j] = pi[j] * (gi[j] - dot) * scale;
        for (int64_t j = hi + 1; j < a.K; ++j) gi[j] = 0;
      }
      // content term: d(q+u) = G K  [Q, Dh];  dK += G^T (q+u)  [K, Dh]
      gemm<T>(false, false, a.Q, a.Dh, a.K, 1, s.g, a.K, kb, ldkv, 0, s.dqu, a.Dh);
      if (dkv) gemm<T>(true, false, a.K, a.Dh, a.Q, 1, s.g, a.K, s.qu, a.Dh, 1, dkv + b * a.K * ldkv + h * a.Dh, ldkv);
      // position term: scatter G into dBD at m = j+Q-1-i over the visible range
      std::memset(s.bd, 0, sizeof(T) * size_t(a.Q * a.K));
      for (int64_t i = 0; i < a.Q; ++i)
        for (int64_t j = first[b]; j <= a.M + i; ++j) s.bd[i * a.K + (j + a.Q - 1 - i)] = s.g[i * a.K + j];
      gemm<T>(false, false, a.Q, a.Dh, a.K, 1, s.bd, a.K, rk + h * a.Dh, a.HD, 0, s.dqv, a.Dh);
      if (drk) gemm<T>(true, false, a.K, a.Dh, a.Q, 1, s.bd, a.K, s.qv, a.Dh, 1, drk + h * a.Dh, a.HD);
      for (int64_t i = 0; i < a.Q; ++i)
        for (int64_t e = 0; e < a.Dh; ++e) {
          const T gu = s.dqu[i * a.Dh + e], gv = s.dqv[i * a.Dh + e];
          if (dq) dq[(b * a.Q + i) * a.HD + h * a.Dh + e] += gu + gv;
          if (du) du[h * a.Dh + e] += gu;
          if (dv) dv[h * a.Dh + e] += gv;
        }
    }
  }
}

}  // namespace

template <class T>
Var<T> rel_attention(const Var<T>& q, const Var<T>& kv, const Var<T>& rk, const Var<T>& u, const Var<T>& v,
                     const std::vector<int64_t>& first_key, int64_t n_head, double dropatt, Rng& rng, bool training) {
  const Shape &sq = q.shape(), &skv = kv.shape(), &sr = rk.shape();
  GXL_CHECK(sq.nd == 3 && skv.nd == 3 && sr.nd == 2,
            "rel_attention: expected q [B, Q, HD], kv [B, K, 2HD], rk [K, HD]; got ", sq.str(), ", ", skv.str(), ", ",
            sr.str());
  const int64_t B = sq[0], Q = sq[1], HD = sq[2], K = skv[1], H = n_head;
  GXL_CHECK(H > 0 && HD % H == 0, "rel_attention: width ", HD, " is not a multiple of ", H, " heads");
  const int64_t Dh = HD / H, M = K - Q;
  GXL_CHECK(skv[0] == B && skv[2] == 2 * HD && K >= Q, "rel_attention: kv ", skv.str(), " does not match q ", sq.str());
  GXL_CHECK(sr[0] == K && sr[1] == HD, "rel_attention: rk ", sr.str(), " must be [", K, ", ", HD, "]");
  GXL_CHECK(u.shape() == Shape({H, Dh}) && v.shape() == Shape({H, Dh}), "rel_attention: r_w_bias ", u.shape().str(),
            " and r_r_bias ", v.shape().str(), " must be [", H, ", ", Dh, "]");
  GXL_CHECK(int64_t(first_key.size()) == B, "rel_attention: ", first_key.size(), " lane offsets for ", B, " lanes");
  for (int64_t b = 0; b < B; ++b)
    GXL_CHECK(first_key[size_t(b)] >= 0 && first_key[size_t(b)] <= M, "rel_attention: lane ", b, " first key ",
              first_key[size_t(b)], " outside [0, ", M, "]");

  Var<T> out = q.tape->make("rel_attention", {B, Q, HD}, {q, kv, rk, u, v}, rel_attention_backward<T>);
  Tape<T>& tape = *out.tape;
  const AttnDims a{B, Q, K, M, H, Dh, HD};
  const bool use_drop = training && dropatt > 0;
  const T scale = T(1.0 / std::sqrt(double(Dh)));
  int64_t* first = tape.template alloc<int64_t>(B);
  for (int64_t b = 0; b < B; ++b) first[b] = first_key[size_t(b)];
  T* rowmax = tape.alloc(B * H * Q);
  T* rowinv = tape.alloc(B * H * Q);
  tape.template save<RelAttnState<T>>(out) = {a,        scale,      first, rowmax, rowinv, use_drop ? dropatt : 0.0,
                                              rng.seed, rng.counter};
  const DropMask drop_rng(rng, dropatt);  // the mask is element x = ((b H + h) Q + i) K + j of this stream, not stored
  const T keep = use_drop ? T(1.0 / (1.0 - dropatt)) : T(1);
  if (use_drop) rng.skip(uint64_t(B * H * Q * K));

  const T *qd = q.data(), *kvd = kv.data(), *rkd = rk.data(), *ud = u.data(), *vd = v.data();
  T* o = out.data();
  const int nt = omp_get_max_threads();
  T* base = tape.alloc(int64_t(nt) * scratch_per_thread(a));
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t bh = 0; bh < B * H; ++bh) {
    const int64_t b = bh / H, h = bh % H;
    Scratch<T> s = scratch_for(base, omp_get_thread_num(), a);
    attend_head(lane_head(a, first, kvd, rkd, b, h), qd + b * Q * HD + h * Dh, HD, ud + h * Dh, vd + h * Dh, scale,
                s.qu, s.qv, s.bd, s.p, rowmax + bh * Q, rowinv + bh * Q, use_drop ? &drop_rng : nullptr, bh * Q * K,
                keep, o + b * Q * HD + h * Dh);
  }
  return out;
}

template <class T>
void rel_attention_segments(Tape<T>& tape, const T* q, int64_t ldq, const T* kv, int64_t held, int64_t N, int64_t b0,
                            int64_t seg_len, int64_t mem_len, const T* rk, int64_t K, const T* u, const T* v,
                            int64_t n_head, int64_t d_head, T* o) {
  const int64_t H = n_head, Dh = d_head, HD = H * Dh, W = 2 * HD;
  const int64_t Qc = std::min(seg_len, N), G = (N + Qc - 1) / Qc;
  GXL_CHECK(std::min(mem_len, b0 + (G - 1) * Qc) + Qc <= K, "rel_attention_segments: table of ", K,
            " positions is too short");
  GXL_CHECK(std::min(mem_len, b0) <= held, "rel_attention_segments: ", held, " rows before the run, the first ",
            "segment needs ", std::min(mem_len, b0));
  const T scale = T(1.0 / std::sqrt(double(Dh)));
  const int nt = omp_get_max_threads();
  const int64_t per = 2 * Qc * Dh + 2 * Qc * K + 2 * Qc;
  T* scratch = tape.alloc(int64_t(nt) * per);
  // one (segment, head) pair per task: [n, Kw] scores and probabilities in the thread's scratch
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t gh = 0; gh < G * H; ++gh) {
    const int64_t g = gh / H, h = gh % H;
    const int64_t r0 = g * Qc, n = std::min(Qc, N - r0), Mg = std::min(mem_len, b0 + r0), Kw = Mg + n;
    T* qu = scratch + int64_t(omp_get_thread_num()) * per;
    T* qv = qu + Qc * Dh;
    T* P = qv + Qc * Dh;  // [n, Kw]
    T* bd = P + Qc * K;   // [n, Kw]
    T* stats = bd + Qc * K;
    // segment g's keys are the Kw rows of kv that end with it: its memory is simply the rows before it; its
    // distances Kw-1 .. 0 are the last Kw rows of the table
    const HeadOperands<T> op{n, Kw, Mg, 0, Dh, HD, kv + (held + r0 - Mg) * W + h * Dh, W, rk + (K - Kw) * HD + h * Dh};
    attend_head(op, q + r0 * ldq + h * Dh, ldq, u + h * Dh, v + h * Dh, scale, qu, qv, bd, P, stats, stats + Qc,
                static_cast<const DropMask*>(nullptr), 0, T(1), o + r0 * HD + h * Dh);
  }
}

template <class T>
Var<T> rel_attention_composite(const Var<T>& q, const Var<T>& kv, const Var<T>& rk, const Var<T>& u, const Var<T>& v,
                               const std::vector<int64_t>& first_key, int64_t n_head) {
  Tape<T>& t = *q.tape;
  const int64_t B = q.shape()[0], Q = q.shape()[1], HD = q.shape()[2], K = kv.shape()[1], H = n_head, Dh = HD / H;
  const int64_t M = K - Q;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Var<T>> lanes;
  for (int64_t b = 0; b < B; ++b) {
    Var<T> qb = reshape(narrow(q, 0, b, 1), Shape{Q, HD});
    Var<T> kvb = reshape(narrow(kv, 0, b, 1), Shape{K, 2 * HD});
    std::vector<T> maskv(size_t(Q * K));
    std::vector<int64_t> gather(size_t(Q * K));
    for (int64_t i = 0; i < Q; ++i)
      for (int64_t j = 0; j < K; ++j) {
        const bool vis = j >= first_key[size_t(b)] && j <= M + i;
        maskv[size_t(i * K + j)] = vis ? T(0) : T(-inf);
        gather[size_t(i * K + j)] = vis ? j + Q - 1 - i : 0;  // hidden entries read any row; the mask zeroes them
      }
    Var<T> mask = t.input({Q, K}, maskv.data(), false);
    std::vector<Var<T>> heads;
    for (int64_t h = 0; h < H; ++h) {
      Var<T> qh = narrow(qb, 1, h * Dh, Dh);
      Var<T> kh = narrow(kvb, 1, h * Dh, Dh);
      Var<T> vh = narrow(kvb, 1, HD + h * Dh, Dh);
      Var<T> rh = narrow(rk, 1, h * Dh, Dh);
      Var<T> uh = reshape(narrow(u, 0, h, 1), Shape{Dh});
      Var<T> vbh = reshape(narrow(v, 0, h, 1), Shape{Dh});
      Var<T> ac = matmul(add(qh, uh), kh, false, true);                        // [Q, K]
      Var<T> rg = reshape(index_select(rh, gather), Shape{Q, K, Dh});          // rk_{j+Q-1-i}
      Var<T> bd = sum(mul(reshape(add(qh, vbh), Shape{Q, 1, Dh}), rg), {-1});  // [Q, K]
      Var<T> s = mul_scalar(add(ac, bd), 1.0 / std::sqrt(double(Dh)));
      heads.push_back(matmul(softmax(s, &mask), vh));  // [Q, Dh]
    }
    lanes.push_back(reshape(concat(heads, 1), Shape{1, Q, HD}));
  }
  return concat(lanes, 0);
}

template <class T>
RelMultiHeadAttn<T>::RelMultiHeadAttn(ParamStore<T>& ps, const std::string& name, Kind k, int64_t d_model,
                                      int64_t heads, int64_t dh, double p, double patt)
    : kind(k), d(d_model), n_head(heads), d_head(dh), dropout(p), dropatt(patt) {
  const int64_t HD = heads * dh;
  if (kind == kSelf) {
    qkv_net = Linear<T>(ps, name + ".qkv_net", d, 3 * HD, false);
  } else {
    q_net = Linear<T>(ps, name + ".q_net", d, HD, false);
    kv_net = Linear<T>(ps, name + ".kv_net", d, 2 * HD, false);
  }
  r_net = Linear<T>(ps, name + ".r_net", d, HD, false);
  o_net = Linear<T>(ps, name + ".o_net", HD, d, false);
  norm = LayerNorm<T>(ps, name + ".layer_norm", d);
}

template <class T>
Var<T> RelMultiHeadAttn<T>::operator()(const Context<T>& ctx, const Var<T>& z, const Var<T>& c, const Var<T>& mem,
                                       const Var<T>& u, const Var<T>& v, const std::vector<int64_t>& first_key) const {
  const int64_t HD = n_head * d_head;
  const bool has_mem = mem.valid() && mem.shape()[1] > 0;
  const int64_t Q = c.shape()[1], K = Q + (has_mem ? mem.shape()[1] : 0);
  // step 2: projections. Self: rows 0..HD-1 of qkv_net are q (current rows only), rows HD..3HD-1 are k, v.
  // (q is made first: the tape's order fixes the order in which backward sums into z's gradient.)
  Var<T> q, wkv;
  if (kind == kSelf) {
    // row blocks of the [3HD, d] weight as parameter views: no copy of the slice, no gradient buffer for it
    Var<T> w = ctx.p(qkv_net.weight);
    const Node<T>& wn = ctx.tape.node(w);
    const int64_t off = HD * d;
    q = linear(z, ctx.tape.param(wn.val, wn.grad, {HD, d}, wn.touched), Var<T>{});
    wkv = ctx.tape.param(wn.val + off, wn.grad ? wn.grad + off : nullptr, {2 * HD, d}, wn.touched);
  } else {
    q = q_net(ctx, z);
    wkv = ctx.p(kv_net.weight);
  }
  // step 1: c^ = [mem ; c]  [B, K, d], then its keys and values [B, K, 2HD]
  Var<T> chat = has_mem ? concat(std::vector<Var<T>>{mem, c}, 1) : c;
  // memory is detached: its rows' dx would be thrown away, so backward does not compute it (2/3 of that gemm)
  Var<T> kv =
      has_mem && !mem.requires_grad() ? linear_skip_rows(chat, wkv, Var<T>{}, K - Q) : linear(chat, wkv, Var<T>{});
  // step 3: positions for distances K-1 .. 0
  Var<T> rk = positions(ctx, K);
  // steps 4-6
  Var<T> o = rel_attention(q, kv, rk, u, v, first_key, n_head, dropatt, ctx.rng, ctx.training);
  return residual_norm(ctx, z, o);
}

template <class T>
Var<T> RelMultiHeadAttn<T>::positions(const Context<T>& ctx, int64_t K) const {
  return r_net(ctx, gxl::dropout(relative_positions(ctx.tape, K, d), dropout, ctx.rng, ctx.training));
}

template <class T>
Var<T> RelMultiHeadAttn<T>::residual_norm(const Context<T>& ctx, const Var<T>& z, const Var<T>& o) const {
  Var<T> a = linear_dropout(o, ctx.p(o_net.weight), Var<T>{}, dropout, ctx.rng, ctx.training);  // o_net, Drop
  return norm(ctx, add(z, a));
}

template Var<float> rel_attention(const Var<float>&, const Var<float>&, const Var<float>&, const Var<float>&,
                                  const Var<float>&, const std::vector<int64_t>&, int64_t, double, Rng&, bool);
template Var<double> rel_attention(const Var<double>&, const Var<double>&, const Var<double>&, const Var<double>&,
                                   const Var<double>&, const std::vector<int64_t>&, int64_t, double, Rng&, bool);
template void rel_attention_segments(Tape<float>&, const float*, int64_t, const float*, int64_t, int64_t, int64_t,
                                     int64_t, int64_t, const float*, int64_t, const float*, const float*, int64_t,
                                     int64_t, float*);
template void rel_attention_segments(Tape<double>&, const double*, int64_t, const double*, int64_t, int64_t, int64_t,
                                     int64_t, int64_t, const double*, int64_t, const double*, const double*, int64_t,
                                     int64_t, double*);
template Var<float> rel_attention_composite(const Var<float>&, const Var<float>&, const Var<float>&, const Var<float>&,
                                            const Var<float>&, const std::vector<int64_t>&, int64_t);
template Var<double> rel_attention_composite(const Var<double>&, const Var<double>&, const Var<double>&,
                                             const Var<double>&, const Var<double>&, const std::vector<int64_t>&,
                                             int64_t);
template struct RelMultiHeadAttn<float>;
template struct RelMultiHeadAttn<double>;

}  // namespace gxl
