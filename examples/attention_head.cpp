// Chapter 5 (docs/internals/05-attention.md): one relative-attention head on toy sizes, Q = 3 queries and
// M = 2 memory rows (K = 5 keys). It prints which row of the position table each score uses, the score matrix
// S_ij = ((q_i + u).k_j + (q_i + v).rk_{j+Q-1-i}) / sqrt(Dh), and checks the fused kernel (rel_attention)
// against the composite one (rel_attention_composite), the readable statement of the same computation.
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/rng.h"
#include "nn/attention.h"
#include "nn/positional.h"

using namespace gxl;

int main() {
  constexpr int64_t Q = 3, M = 2, K = M + Q, Dh = 4;
  std::printf("Q = %lld queries, M = %lld memory rows, K = %lld keys. Query i sits at key M+i.\n", (long long)Q,
              (long long)M, (long long)K);
  std::printf("rk row r encodes distance K-1-r; entry (i, j) reads row j+Q-1-i, distance M+i-j:\n");
  for (int64_t i = 0; i < Q; ++i) {
    std::printf("  i=%lld:", (long long)i);
    for (int64_t j = 0; j < K; ++j) {
      if (j <= M + i)
        std::printf("  row %lld (d=%lld)", (long long)(j + Q - 1 - i), (long long)(M + i - j));
      else
        std::printf(j + 1 < K ? "  %-11s" : "  %s", "future");  // no trailing blanks
    }
    std::printf("\n");
  }

  // Random q, k, v, biases; rk is the sinusoid table itself (r_net = identity, for reading).
  Rng r(3);
  auto rnd = [&](int64_t n) {
    std::vector<double> v(static_cast<size_t>(n));
    for (auto& x : v) x = std::round(r.uniform(-1, 1) * 100) / 100;  // two decimals: readable
    return v;
  };
  const std::vector<double> q = rnd(Q * Dh), kv = rnd(K * 2 * Dh), u = rnd(Dh), vb = rnd(Dh);
  const std::vector<double>& rk = relative_position_table<double>(K, Dh);

  // The score matrix by hand, exactly as the formula reads.
  std::printf("scores S (x 1000, rounded; '-inf' = masked future key):\n");
  std::vector<double> S(size_t(Q * K), -INFINITY);
  for (int64_t i = 0; i < Q; ++i) {
    std::printf(" ");
    for (int64_t j = 0; j < K; ++j) {
      if (j <= M + i) {
        double ac = 0, bd = 0;
        for (int64_t d = 0; d < Dh; ++d) {
          ac += (q[size_t(i * Dh + d)] + u[size_t(d)]) * kv[size_t(j * 2 * Dh + d)];
          bd += (q[size_t(i * Dh + d)] + vb[size_t(d)]) * rk[size_t((j + Q - 1 - i) * Dh + d)];
        }
        S[size_t(i * K + j)] = (ac + bd) / std::sqrt(double(Dh));
        std::printf(" %6.0f", std::round(S[size_t(i * K + j)] * 1000));
      } else {
        std::printf(" %6s", "-inf");
      }
    }
    std::printf("\n");
  }

  // The engine: fused and composite, against softmax(S) V from the hand-made scores.
  Tape<double> t;
  Var<double> qv = t.input({1, Q, Dh}, q.data(), true), kvv = t.input({1, K, 2 * Dh}, kv.data(), true);
  Var<double> rkv = t.input({K, Dh}, rk.data(), true);
  Var<double> uv = t.input({1, Dh}, u.data(), true), vv = t.input({1, Dh}, vb.data(), true);
  Rng drop(0);
  Var<double> fused = rel_attention(qv, kvv, rkv, uv, vv, {0}, 1, 0.0, drop, false);
  Var<double> comp = rel_attention_composite(qv, kvv, rkv, uv, vv, {0}, 1);
  double worst_fc = 0, worst_hand = 0;
  for (int64_t i = 0; i < Q; ++i) {
    double mx = -INFINITY, z = 0;
    for (int64_t j = 0; j <= M + i; ++j) mx = std::max(mx, S[size_t(i * K + j)]);
    for (int64_t j = 0; j <= M + i; ++j) z += std::exp(S[size_t(i * K + j)] - mx);
    for (int64_t d = 0; d < Dh; ++d) {
      double o = 0;
      for (int64_t j = 0; j <= M + i; ++j)
        o += std::exp(S[size_t(i * K + j)] - mx) / z * kv[size_t(j * 2 * Dh + Dh + d)];
      const size_t k = size_t(i * Dh + d);
      worst_fc = std::max(worst_fc, std::abs(fused.data()[k] - comp.data()[k]));
      worst_hand = std::max(worst_hand, std::abs(fused.data()[k] - o));
    }
  }
  const bool ok = worst_fc < 1e-12 && worst_hand < 1e-12;
  std::printf("fused vs composite: %s; fused vs softmax(S) V by hand: %s\n", worst_fc < 1e-12 ? "equal" : "DIFFER",
              worst_hand < 1e-12 ? "equal" : "DIFFER");
  return ok ? 0 : 1;
}
