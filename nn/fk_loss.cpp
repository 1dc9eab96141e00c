#include "nn/fk_loss.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/ops.h"

namespace gxl {

void validate(const FkLossWeights& w) {
  const struct {
    const char* name;
    double v;
  } all[] = {{"rot", w.rot}, {"pos", w.pos}, {"vel", w.vel}, {"acc", w.acc}, {"kin", w.kin}};
  for (const auto& x : all)
    GXL_CHECK(std::isfinite(x.v) && x.v >= 0, "fk loss: weight '", x.name, "' must be finite and >= 0, got ", x.v);
}

namespace {

constexpr double kNormEps = 1e-8;

// Skeleton data of all lanes, copied into the tape arena so the node owns it until clear().
struct FkGeom {
  int B, Q, J, E;
  const int32_t* parent;      // [J]
  const int32_t* end_parent;  // [E]
  const int32_t* order;       // [J+E]: joint index, or J + end-site index
  const double* trans;        // [B, J, 3]
  const double* end_off;      // [B, E, 3]
  const int32_t* mcol;        // [J, 3]: target column of a predicted translation, -1 = fixed; null if none
  int K;                      // predicted translations: P = 3 + 6J + K
};

// Local translation of joint j: the skeleton's, or the frame's value where the target predicts it.
template <class T>
inline void joint_translation(const FkGeom& g, const T* y, const double* trans, int j, T* t) {
  for (int c = 0; c < 3; ++c) {
    const int32_t col = g.mcol ? g.mcol[3 * j + c] : -1;
    t[c] = col >= 0 ? y[col] : T(trans[3 * j + c]);
  }
}

// Per-joint state of one frame: Gram-Schmidt pieces, local M and global G (3x3 row-major), p.
template <class T>
struct JointState {
  T b1[3], b2[3], n1, n2, s;  // s = b1.a2
  T M[9], G[9], p[3];
};

template <class T>
inline T dot3(const T* a, const T* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Frame forward: y [P] -> st [J]. Matrix columns are b1, b2, b3 = b1 x b2.
template <class T>
void frame_forward(const FkGeom& g, const T* y, const double* trans, JointState<T>* st) {
  for (int j = 0; j < g.J; ++j) {
    JointState<T>& s = st[j];
    const T* a1 = y + 3 + 6 * j;
    const T* a2 = a1 + 3;
    s.n1 = std::max<T>(std::sqrt(dot3(a1, a1)), T(kNormEps));
    for (int k = 0; k < 3; ++k) s.b1[k] = a1[k] / s.n1;
    s.s = dot3(s.b1, a2);
    T r[3];
    for (int k = 0; k < 3; ++k) r[k] = a2[k] - s.s * s.b1[k];
    s.n2 = std::max<T>(std::sqrt(dot3(r, r)), T(kNormEps));
    for (int k = 0; k < 3; ++k) s.b2[k] = r[k] / s.n2;
    const T b3[3] = {s.b1[1] * s.b2[2] - s.b1[2] * s.b2[1], s.b1[2] * s.b2[0] - s.b1[0] * s.b2[2],
                     s.b1[0] * s.b2[1] - s.b1[1] * s.b2[0]};
    for (int k = 0; k < 3; ++k) {
      s.M[3 * k] = s.b1[k];
      s.M[3 * k + 1] = s.b2[k];
      s.M[3 * k + 2] = b3[k];
    }
    const int q = g.parent[j];
    if (q < 0) {
      for (int k = 0; k < 9; ++k) s.G[k] = s.M[k];
      for (int k = 0; k < 3; ++k) s.p[k] = y[k];
    } else {
      const T* Gq = st[q].G;
      T t[3];
      joint_translation(g, y, trans, j, t);
      for (int r0 = 0; r0 < 3; ++r0) {
        for (int c = 0; c < 3; ++c)
          s.G[3 * r0 + c] = Gq[3 * r0] * s.M[c] + Gq[3 * r0 + 1] * s.M[3 + c] + Gq[3 * r0 + 2] * s.M[6 + c];
        s.p[r0] = st[q].p[r0] + Gq[3 * r0] * t[0] + Gq[3 * r0 + 1] * t[1] + Gq[3 * r0 + 2] * t[2];
      }
    }
  }
}

// y [B*Q, P] -> out [B*Q, N, 3]
template <class T>
void fk_forward_all(const FkGeom& g, const T* y, T* out) {
  const int64_t F = int64_t(g.B) * g.Q, P = 3 + 6 * int64_t(g.J) + g.K, N = g.J + g.E;
#pragma omp parallel if (F * g.J >= 4096)
  {
    std::vector<JointState<T>> st(size_t(g.J));
#pragma omp for schedule(static)
    for (int64_t f = 0; f < F; ++f) {
      const int b = int(f / g.Q);
      frame_forward(g, y + f * P, g.trans + size_t(b) * g.J * 3, st.data());
      T* o = out + f * N * 3;
      for (int64_t n = 0; n < N; ++n) {
        const int k = g.order[n];
        if (k < g.J) {
          for (int c = 0; c < 3; ++c) o[3 * n + c] = st[k].p[c];
        } else {
          const int e = k - g.J, q = g.end_parent[e];
          const double* off = g.end_off + (size_t(b) * g.E + e) * 3;
          const T* G = st[q].G;
          for (int r = 0; r < 3; ++r)
            o[3 * n + r] = st[q].p[r] + G[3 * r] * T(off[0]) + G[3 * r + 1] * T(off[1]) + G[3 * r + 2] * T(off[2]);
        }
      }
    }
  }
}

// Reverse sweep. gout [B*Q, N, 3] -> gy [B*Q, P] (added). The forward is recomputed per frame, so
// the node saves nothing but its input.
template <class T>
void fk_backward(Tape<T>& t, Node<T>& n) {
  Node<T>& X = t.node(n.in[0]);
  if (!X.requires_grad) return;
  const FkGeom& g = Tape<T>::template saved<FkGeom>(n);
  const T* y = X.val;
  T* gy = t.grad_of(n.in[0]);
  const T* gout = n.grad;
  const int64_t F = int64_t(g.B) * g.Q, P = 3 + 6 * int64_t(g.J) + g.K, N = g.J + g.E;
#pragma omp parallel if (F * g.J >= 4096)
  {
    std::vector<JointState<T>> st(size_t(g.J));
    std::vector<T> gp(size_t(g.J) * 3), gG(size_t(g.J) * 9);
#pragma omp for schedule(static)
    for (int64_t f = 0; f < F; ++f) {
      const int b = int(f / g.Q);
      const double* trans = g.trans + size_t(b) * g.J * 3;
      frame_forward(g, y + f * P, trans, st.data());
      std::fill(gp.begin(), gp.end(), T(0));
      std::fill(gG.begin(), gG.end(), T(0));
      const T* go = gout + f * N * 3;
      for (int64_t nd = 0; nd < N; ++nd) {
        const int k = g.order[nd];
        const T* o = go + 3 * nd;
        if (k < g.J) {
          for (int c = 0; c < 3; ++c) gp[3 * k + c] += o[c];
        } else {
          // p_e = p_q + G_q off: dp_q += o, dG_q += o off^T
          const int e = k - g.J, q = g.end_parent[e];
          const double* off = g.end_off + (size_t(b) * g.E + e) * 3;
          for (int r = 0; r < 3; ++r) {
            gp[3 * q + r] += o[r];
            for (int c = 0; c < 3; ++c) gG[9 * q + 3 * r + c] += o[r] * T(off[c]);
          }
        }
      }
      T* gyf = gy + f * P;
      for (int j = g.J - 1; j >= 0; --j) {
        const JointState<T>& s = st[j];
        const int q = g.parent[j];
        const T* gGj = &gG[9 * j];
        T gM[9];
        if (q < 0) {
          for (int c = 0; c < 3; ++c) gyf[c] += gp[3 * j + c];
          for (int k = 0; k < 9; ++k) gM[k] = gGj[k];
        } else {
          const T* Gq = st[q].G;
          T tj[3];
          joint_translation(g, y + f * P, trans, j, tj);
          T* gGq = &gG[9 * q];
          for (int r = 0; r < 3; ++r) {
            gp[3 * q + r] += gp[3 * j + r];
            for (int c = 0; c < 3; ++c) {
              // p_j = p_q + G_q t_j and G_j = G_q M_j: dG_q += gp_j t_j^T + dG_j M_j^T
              gGq[3 * r + c] += gp[3 * j + r] * tj[c] + gGj[3 * r] * s.M[3 * c] + gGj[3 * r + 1] * s.M[3 * c + 1] +
                                gGj[3 * r + 2] * s.M[3 * c + 2];
              // dM_j = G_q^T dG_j
              gM[3 * r + c] = Gq[r] * gGj[c] + Gq[3 + r] * gGj[3 + c] + Gq[6 + r] * gGj[6 + c];
            }
          }
          // predicted t_j: dt_j = G_q^T dp_j
          for (int c = 0; g.mcol && c < 3; ++c)
            if (g.mcol[3 * j + c] >= 0)
              gyf[g.mcol[3 * j + c]] += Gq[c] * gp[3 * j] + Gq[3 + c] * gp[3 * j + 1] + Gq[6 + c] * gp[3 * j + 2];
        }
        // Gram-Schmidt backward. Columns of M: b1, b2, b3 = b1 x b2.
        T gb1[3], gb2[3];
        const T gb3[3] = {gM[2], gM[5], gM[8]};
        for (int k = 0; k < 3; ++k) {
          gb1[k] = gM[3 * k];
          gb2[k] = gM[3 * k + 1];
        }
        // d(b1 x b2): gb1 += b2 x gb3, gb2 += gb3 x b1
        gb1[0] += s.b2[1] * gb3[2] - s.b2[2] * gb3[1];
        gb1[1] += s.b2[2] * gb3[0] - s.b2[0] * gb3[2];
        gb1[2] += s.b2[0] * gb3[1] - s.b2[1] * gb3[0];
        gb2[0] += gb3[1] * s.b1[2] - gb3[2] * s.b1[1];
        gb2[1] += gb3[2] * s.b1[0] - gb3[0] * s.b1[2];
        gb2[2] += gb3[0] * s.b1[1] - gb3[1] * s.b1[0];
        const T* a2 = y + f * P + 3 + 6 * j + 3;
        // b2 = r / max(|r|, eps)
        T gr[3];
        const bool clamp2 = s.n2 <= T(kNormEps);
        const T pb2 = clamp2 ? T(0) : dot3(s.b2, gb2);
        for (int k = 0; k < 3; ++k) gr[k] = (gb2[k] - s.b2[k] * pb2) / s.n2;
        // r = a2 - s b1, s = b1.a2
        const T gs = -dot3(s.b1, gr);
        T* ga1 = gyf + 3 + 6 * j;
        T* ga2 = ga1 + 3;
        for (int k = 0; k < 3; ++k) {
          ga2[k] += gr[k] + gs * s.b1[k];
          gb1[k] += -s.s * gr[k] + gs * a2[k];
        }
        // b1 = a1 / max(|a1|, eps)
        const bool clamp1 = s.n1 <= T(kNormEps);
        const T pb1 = clamp1 ? T(0) : dot3(s.b1, gb1);
        for (int k = 0; k < 3; ++k) ga1[k] += (gb1[k] - s.b1[k] * pb1) / s.n1;
      }
    }
  }
}

}  // namespace

template <class T>
Var<T> fk_positions(const Var<T>& y, const std::vector<const Skeleton*>& lanes) {
  const Shape& sy = y.shape();
  GXL_CHECK(sy.nd == 3, "fk_positions: y must be [B, Q, P], got ", sy.str());
  GXL_CHECK(!lanes.empty() && int64_t(lanes.size()) == sy.d[0], "fk_positions: ", lanes.size(),
            " lane skeletons for B = ", sy.d[0]);
  const Skeleton& s0 = *lanes[0];
  const int J = s0.num_joints(), E = s0.num_end_sites(), K = int(s0.moving.size());
  GXL_CHECK(sy.d[2] == 3 + 6 * int64_t(J) + K, "fk_positions: y has P = ", sy.d[2], ", the skeleton has ", J,
            " joints and ", K, " predicted translations (P = ", 3 + 6 * J + K, ")");
  for (size_t b = 0; b < lanes.size(); ++b) {
    const Skeleton& s = *lanes[b];
    GXL_CHECK(s.num_joints() == J && s.num_end_sites() == E && s.parent == s0.parent &&
                  s.end_site_parent == s0.end_site_parent && s.node_order == s0.node_order && s.moving == s0.moving,
              "fk_positions: lane ", b, "'s skeleton has a different topology from lane 0's (", s.num_joints(),
              " joints, ", s.num_end_sites(), " end sites vs ", J, ", ", E, ")");
  }
  Tape<T>& tp = *y.tape;
  const int B = int(sy.d[0]), Q = int(sy.d[1]), N = J + E;
  int32_t* parent = tp.template alloc<int32_t>(J);
  int32_t* end_parent = tp.template alloc<int32_t>(std::max(E, 1));
  int32_t* order = tp.template alloc<int32_t>(N);
  double* trans = tp.template alloc<double>(int64_t(B) * J * 3);
  double* end_off = tp.template alloc<double>(std::max<int64_t>(int64_t(B) * E * 3, 1));
  for (int j = 0; j < J; ++j) parent[j] = s0.parent[j];
  for (int e = 0; e < E; ++e) end_parent[e] = s0.end_site_parent[e];
  for (int n = 0; n < N; ++n) order[n] = s0.node_order[n];
  for (int b = 0; b < B; ++b) {
    for (int j = 0; j < J; ++j)
      for (int c = 0; c < 3; ++c) trans[(size_t(b) * J + j) * 3 + c] = lanes[b]->local_translation[j][c];
    for (int e = 0; e < E; ++e)
      for (int c = 0; c < 3; ++c) end_off[(size_t(b) * E + e) * 3 + c] = lanes[b]->end_site_offset[e][c];
  }
  int32_t* mcol = nullptr;
  if (K > 0) {
    mcol = tp.template alloc<int32_t>(int64_t(J) * 3);
    for (int i = 0; i < 3 * J; ++i) mcol[i] = -1;
    for (int k = 0; k < K; ++k) mcol[3 * s0.moving[k][0] + s0.moving[k][1]] = 3 + 6 * J + k;
  }
  Var<T> out = tp.make("fk_positions", Shape{B, Q, N, 3}, {y}, fk_backward<T>);
  FkGeom& g = tp.template save<FkGeom>(out);
  g = FkGeom{B, Q, J, E, parent, end_parent, order, trans, end_off, mcol, K};
  fk_forward_all(g, y.data(), out.data());
  return out;
}

template <class T>
FkLossTerms<T> fk_loss(const Var<T>& pred, const Var<T>& target, const NormStats& stats,
                       const std::vector<const Skeleton*>& lanes, const FkLossWeights& w,
                       const std::vector<uint8_t>& fingers) {
  validate(w);
  const Shape& sp = pred.shape();
  GXL_CHECK(sp == target.shape(), "fk_loss: prediction ", sp.str(), " and target ", target.shape().str(), " differ");
  GXL_CHECK(sp.nd == 3 && sp.d[2] == stats.dim(), "fk_loss: expected [B, Q, ", stats.dim(),
            "] (the norm stats' dim), got ", sp.str());
  Tape<T>& tp = *pred.tape;
  const int64_t P = sp.d[2], Q = sp.d[1];
  std::vector<T> sd(static_cast<size_t>(P)), mu(static_cast<size_t>(P));
  for (int64_t d = 0; d < P; ++d) {
    sd[d] = T(stats.std[d]);
    mu[d] = T(stats.mean[d]);
  }
  const Var<T> vsd = tp.input(Shape{P}, sd.data(), false), vmu = tp.input(Shape{P}, mu.data(), false);

  // Constant dims (stats.constant) are not predicted: the prediction is pinned to 0 there, so they add no
  // gradient, and L_r averages over the predicted dims only, as if they had been dropped from the vector.
  // Hundreds of free constant dims would each feed the shared layers an L1 sign gradient of pure noise
  // and shrink L_r's weight against the FK terms (docs/learning.md).
  const std::vector<float> keep = stats.predicted_mask();
  int64_t n_pred = 0;
  for (float k : keep) n_pred += k > 0;
  GXL_CHECK(n_pred > 0, "fk_loss: every target dimension is constant; nothing to learn");
  // Lanes without finger capture: their finger joints' dims and nodes leave the loss the same way.
  const int64_t B = sp.d[0];
  GXL_CHECK(fingers.empty() || int64_t(fingers.size()) == B, "fk_loss: ", fingers.size(), " finger flags for ", B,
            " lanes");
  std::vector<uint8_t> fj;  // [J] finger joints, filled when some lane lacks fingers
  for (uint8_t f : fingers)
    if (!f && fj.empty()) fj = finger_joints(*lanes.at(0));
  const bool mask_fingers = std::find(fj.begin(), fj.end(), uint8_t(1)) != fj.end();
  Var<T> y = pred, yt = target;
  double rot_scale = double(P) / double(n_pred), node_scale = 1.0;
  std::vector<T> node_mask;  // [B, Q, N, 3] when mask_fingers
  if (mask_fingers) {
    const Skeleton& s0 = *lanes[0];
    const int J = s0.num_joints(), N = s0.num_nodes();
    std::vector<uint8_t> fdim(size_t(P), 0), fnode(size_t(N), 0);  // finger dims of the target, finger nodes
    for (int j = 0; j < J; ++j)
      if (fj[size_t(j)])
        for (int k = 0; k < 6; ++k) fdim[size_t(3 + 6 * j + k)] = 1;
    for (size_t k = 0; k < s0.moving.size(); ++k)
      if (fj[size_t(s0.moving[k][0])]) fdim[size_t(3 + 6 * J) + k] = 1;
    for (int n = 0; n < N; ++n) {
      const int k = s0.node_order[size_t(n)];
      fnode[size_t(n)] = k < J ? fj[size_t(k)] : fj[size_t(s0.end_site_parent[size_t(k - J)])];
    }
    std::vector<T> dm(size_t(B * Q * P));
    node_mask.assign(size_t(B * Q * N * 3), T(1));
    int64_t kept_dims = 0, kept_nodes = 0;
    for (int64_t b = 0; b < B; ++b) {
      const bool drop = !fingers[size_t(b)];
      for (int64_t d = 0; d < P; ++d) {
        const T v = T(keep[size_t(d)]) * T(drop && fdim[size_t(d)] ? 0 : 1);
        kept_dims += v > 0;
        for (int64_t q = 0; q < Q; ++q) dm[size_t((b * Q + q) * P + d)] = v;
      }
      for (int n = 0; n < N; ++n) {
        const bool off = drop && fnode[size_t(n)];
        kept_nodes += !off;
        for (int64_t q = 0; q < Q && off; ++q)
          for (int c = 0; c < 3; ++c) node_mask[size_t(((b * Q + q) * N + n) * 3 + c)] = T(0);
      }
    }
    GXL_CHECK(kept_dims > 0, "fk_loss: every target dimension is constant or a finger; nothing to learn");
    const Var<T> m = tp.input(sp, dm.data(), false);
    y = pred * m;
    yt = target * m;
    rot_scale = double(B * P) / double(kept_dims);
    node_scale = double(B * N) / double(kept_nodes);
  } else if (n_pred < P) {
    std::vector<T> km(keep.begin(), keep.end());
    const Var<T> m = tp.input(Shape{P}, km.data(), false);
    y = pred * m;
    yt = target * m;
  }
  FkLossTerms<T> r;
  r.rot = mean(abs(y - yt)) * rot_scale;
  Var<T> p_hat = fk_positions(y * vsd + vmu, lanes);
  Var<T> p = fk_positions(target * vsd + vmu, lanes);
  if (mask_fingers) {
    const Var<T> nm = tp.input(p.shape(), node_mask.data(), false);
    p_hat = p_hat * nm;
    p = p * nm;
  }
  r.pos = mean(abs(p_hat - p));
  const T zero = 0;
  auto zero_term = [&] { return tp.input(Shape{1}, &zero, false); };
  auto diff = [](const Var<T>& x) {  // first difference along Q (axis 1)
    const int64_t q = x.shape().d[1];
    return narrow(x, 1, 1, q - 1) - narrow(x, 1, 0, q - 1);
  };
  if (Q >= 2) {
    const Var<T> v_hat = diff(p_hat), v = diff(p);
    r.vel = mean(abs(v_hat - v));
    r.kin = mean(abs(sum(square(v_hat), {-1}) - sum(square(v), {-1})));
    r.acc = Q >= 3 ? mean(abs(diff(v_hat) - diff(v))) : zero_term();
  } else {
    r.vel = zero_term();
    r.kin = zero_term();
    r.acc = zero_term();
  }
  if (mask_fingers) {  // means over the kept nodes: every node term has the same node count per lane
    r.pos = r.pos * node_scale;
    r.vel = r.vel * node_scale;
    r.acc = r.acc * node_scale;
    r.kin = r.kin * node_scale;
  }
  r.total = reshape(r.rot, Shape{1}) * w.rot + reshape(r.pos, Shape{1}) * w.pos + reshape(r.vel, Shape{1}) * w.vel +
            reshape(r.acc, Shape{1}) * w.acc + reshape(r.kin, Shape{1}) * w.kin;
  return r;
}

template Var<float> fk_positions(const Var<float>&, const std::vector<const Skeleton*>&);
template Var<double> fk_positions(const Var<double>&, const std::vector<const Skeleton*>&);
template FkLossTerms<float> fk_loss(const Var<float>&, const Var<float>&, const NormStats&,
                                    const std::vector<const Skeleton*>&, const FkLossWeights&,
                                    const std::vector<uint8_t>&);
template FkLossTerms<double> fk_loss(const Var<double>&, const Var<double>&, const NormStats&,
                                     const std::vector<const Skeleton*>&, const FkLossWeights&,
                                     const std::vector<uint8_t>&);

}  // namespace gxl
