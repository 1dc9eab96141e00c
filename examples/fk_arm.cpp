// Chapter 6 (docs/internals/06-fk-loss.md): a 3-bone arm (shoulder -> elbow -> wrist -> hand tip) and the
// FK loss on it. A frame is P = 3 + 6J numbers: the root position, then one 6D rotation per joint. FK turns
// them into the positions of every joint and end site with the arm's bone lengths; the loss compares those
// positions (and their velocities, accelerations, squared speeds) with the target's. The analytic gradient
// of the loss w.r.t. the prediction is checked against central finite differences.
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/gradcheck.h"
#include "core/ops.h"
#include "core/rng.h"
#include "nn/fk_loss.h"

using namespace gxl;

int main() {
  Skeleton arm;
  arm.names = {"Shoulder", "Elbow", "Wrist"};
  arm.parent = {-1, 0, 1};
  arm.local_translation = {{0, 0, 0}, {30, 0, 0}, {25, 0, 0}};  // cm: upper arm 30, forearm 25
  arm.end_site_names = {"Hand"};
  arm.end_site_parent = {2};
  arm.end_site_offset = {{8, 0, 0}};
  arm.node_order = {0, 1, 2, 3};  // file order: the three joints, then the end site (index J + 0)
  arm.validate();

  constexpr int64_t B = 1, Q = 4, J = 3, P = 3 + 6 * J;
  NormStats stats;  // identity standardisation: the prediction is in cm and raw 6D
  stats.mean.assign(P, 0.0);
  stats.std.assign(P, 1.0);

  // A target motion: every joint rotates a little about z per frame; 6D = the first two columns of R.
  std::vector<double> target(size_t(B * Q * P), 0.0);
  for (int64_t f = 0; f < Q; ++f)
    for (int64_t j = 0; j < J; ++j) {
      const double a = 0.2 * double(f) * double(j + 1);
      double* r6 = &target[size_t(f * P + 3 + 6 * j)];
      r6[0] = std::cos(a), r6[1] = std::sin(a), r6[2] = 0;   // column 0
      r6[3] = -std::sin(a), r6[4] = std::cos(a), r6[5] = 0;  // column 1
    }
  // Prediction = target + noise kept >= 0.05 away from 0: L1 has a kink where pred == target, and a finite
  // difference across a kink measures the jump, not the gradient.
  std::vector<double> pred = target, grad(pred.size());
  Rng rng(5);
  for (auto& v : pred) {
    const double n = rng.normal(0, 0.2);
    v += n < 0 ? n - 0.05 : n + 0.05;
  }

  const std::vector<const Skeleton*> lanes{&arm};
  {
    Tape<double> t;
    Var<double> p = fk_positions(t.input({B, Q, P}, target.data(), false), lanes);  // [B, Q, N, 3]
    std::printf("target frame 1, positions [N=4, 3] in cm:\n");
    for (int n = 0; n < 4; ++n) {
      const double* x = p.data() + (1 * 4 + n) * 3;
      std::printf("  %-8s %8.3f %8.3f %8.3f\n", n < 3 ? arm.names[size_t(n)].c_str() : "Hand", x[0], x[1], x[2]);
    }
  }

  Tape<double> tape;
  FkLossTerms<double> terms;
  auto loss = [&](bool with_backward) {
    tape.clear();
    std::fill(grad.begin(), grad.end(), 0.0);
    Var<double> yp = tape.param(pred.data(), grad.data(), Shape{B, Q, P});
    Var<double> yt = tape.input({B, Q, P}, target.data(), false);
    terms = fk_loss(yp, yt, stats, lanes);
    if (with_backward) tape.backward(terms.total);
    return terms.total.item();
  };
  loss(false);
  std::printf("loss terms: rot %.4f pos %.4f vel %.4f acc %.4f kin %.4f -> total %.4f\n", terms.rot.item(),
              terms.pos.item(), terms.vel.item(), terms.acc.item(), terms.kin.item(), terms.total.item());

  GradcheckOptions opt;
  opt.eps = 1e-5;  // cm-scale positions: the FK-loss step and tolerance of `gesturexl gradcheck`
  opt.tol = 1e-5;
  const GradcheckReport rep =
      gradcheck(loss, {{"fk_loss.total d/d pred [1,4,21]", pred.data(), grad.data(), int64_t(pred.size())}}, opt);
  std::printf("%s", rep.ok ? "gradient check: PASS\n" : rep.summary().c_str());
  std::printf("worst relative error below 1e-5: %s\n", rep.max_err < 1e-5 ? "yes" : "NO");
  return rep.ok ? 0 : 1;
}
