// Chapter 2 (docs/internals/02-tape.md): a scalar expression and its gradient, micrograd-style.
// Every value is a one-element tensor on a Tape<double>; backward() replays the nodes in reverse and each
// node ADDS its contribution into its inputs' gradients, so `a`, used three times, sums three contributions.
#include <cmath>
#include <cstdio>

#include "core/ops.h"

using namespace gxl;

int main() {
  Tape<double> tape;
  const double a0 = -4.0, b0 = 2.0;
  Var<double> a = tape.input({1}, &a0, /*requires_grad=*/true);
  Var<double> b = tape.input({1}, &b0, true);

  // L = relu(a*b + b^2) * a + exp(b / a)
  Var<double> c = a * b + square(b);  // -8 + 4 = -4
  Var<double> d = relu(c) * a;        // relu(-4) = 0: this branch passes no gradient
  Var<double> e = exp(b / a);         // exp(-0.5)
  Var<double> L = d + e + a * 0.5;    // + a/2
  tape.backward(L);

  std::printf("nodes on the tape: %zu\n", tape.size());
  std::printf("L      = %.6f\n", L.item());
  std::printf("dL/da  = %.6f\n", a.grad()[0]);
  std::printf("dL/db  = %.6f\n", b.grad()[0]);

  // By hand: relu is off (c < 0), so L = exp(b/a) + a/2;
  //   dL/da = -b/a^2 exp(b/a) + 1/2,   dL/db = exp(b/a) / a.
  const double ea = std::exp(b0 / a0);
  const double da = -b0 / (a0 * a0) * ea + 0.5, db = ea / a0;
  std::printf("by hand: dL/da = %.6f, dL/db = %.6f\n", da, db);
  const bool ok = std::abs(da - a.grad()[0]) < 1e-12 && std::abs(db - b.grad()[0]) < 1e-12;
  std::printf("%s\n", ok ? "match" : "MISMATCH");
  return ok ? 0 : 1;
}
