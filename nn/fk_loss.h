// Geometric-kinetic loss L_c of docs/model-spec.md §7, on the tape.
// Contract:
// - fk_positions(y, lanes): y [B, Q, P] de-standardised targets (P = 3 + 6J + K, K = the skeleton's
//   predicted translations, which replace its bone there), lane b uses skeleton
//   *lanes[b] (same topology for all lanes, bone translations may differ) -> [B, Q, N, 3] global
//   positions in cm of every joint and End Site in BVH file order (N = J + E), through
//   Gram-Schmidt -> local matrices -> G_j = G_parent M_j, p_j = p_parent + G_parent t_j, root p =
//   y[0:3]. One fused node; its backward is hand-written (reverse sweep over the chain) and
//   gradient-checked in tests/nn/test_fk_loss.cpp. Normalisation divides by max(|v|, 1e-8), the
//   only place it differs from data/'s plain FK (which completes degenerate 6D deterministically).
// - fk_loss(pred, target, stats, lanes, w): pred/target standardised [B, Q, P]; every term is a
//   mean of absolute differences over its elements:
//     rot = L1(y, y^) on the standardised vectors; pos = L1(p, p^) over [B, Q, N, 3];
//     vel = L1(f'(p), f'(p^)) over [B, Q-1, N, 3]; acc = L1(f''(p), f''(p^)) over [B, Q-2, N, 3];
//     kin = L1(|f'(p)|^2, |f'(p^)|^2) over [B, Q-1, N] (squared speed per node);
//   f', f'' are first/second differences along Q within the segment (no 1/dt). Terms that need more
//   frames than Q holds are 0. total = sum of weight * term; each term is returned for logging.
// - fingers (optional, per lane; empty = all captured): a lane with 0 has no finger capture, so its finger
//   joints (data/skeleton.h finger_joints) and their End Sites are left out of every term, as constant dims
//   are: the prediction is pinned to 0 there (no gradient) and each term averages over what is kept.
#pragma once
#include <cstdint>
#include <vector>

#include "core/tape.h"
#include "data/norm_stats.h"
#include "data/skeleton.h"

namespace gxl {

// Defaults are the spec's lambdas.
struct FkLossWeights {
  double rot = 1.0;   // L_r
  double pos = 0.01;  // L_p
  double vel = 0.5;   // L_v
  double acc = 0.5;   // L_a
  double kin = 0.2;   // L_v2
};

// Throws gxl::Error naming the weight if one is negative or not finite.
void validate(const FkLossWeights& w);

template <class T>
struct FkLossTerms {
  Var<T> total, rot, pos, vel, acc, kin;  // scalars ([1])
};

template <class T>
Var<T> fk_positions(const Var<T>& y, const std::vector<const Skeleton*>& lanes);

template <class T>
FkLossTerms<T> fk_loss(const Var<T>& pred, const Var<T>& target, const NormStats& stats,
                       const std::vector<const Skeleton*>& lanes, const FkLossWeights& w = {},
                       const std::vector<uint8_t>& fingers = {});

}  // namespace gxl
