// Chapter 7 (docs/internals/07-training.md): a two-layer MLP fits sin(x) on [-pi, pi] with AdamW, on the engine.
// The same pieces as the real trainer, at toy size: a ParamStore holds the weights, each step builds a graph on
// the tape, backward() accumulates into the store's gradients, AdamW updates, zero_grad() and clear() reset.
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/ops.h"
#include "core/rng.h"
#include "nn/adamw.h"

using namespace gxl;

int main() {
  constexpr int64_t N = 64, H = 32;  // points, hidden units
  ParamStore<float> ps;
  const int w1 = ps.add("fc1.weight", {H, 1}), b1 = ps.add("fc1.bias", {H});
  const int w2 = ps.add("fc2.weight", {1, H}), b2 = ps.add("fc2.bias", {1});
  ps.allocate();
  Rng rng(1);
  for (int i : {w1, w2}) {  // U(-1/sqrt(in), 1/sqrt(in)), PyTorch's default for Linear
    const double lim = 1.0 / std::sqrt(double(ps.entry(i).shape[1]));
    for (int64_t k = 0; k < ps.entry(i).shape.numel(); ++k) ps.value(i)[k] = float(rng.uniform(-lim, lim));
  }
  for (int64_t k = 0; k < H; ++k) ps.value(b1)[k] = float(rng.uniform(-1, 1));

  std::vector<float> x(N), y(N);
  for (int64_t i = 0; i < N; ++i) {
    x[size_t(i)] = float(-M_PI + 2 * M_PI * double(i) / double(N - 1));
    y[size_t(i)] = std::sin(x[size_t(i)]);
  }

  AdamWOptions opt;
  opt.lr = 1e-2;
  opt.weight_decay = 0;
  AdamW<float> adam(ps, opt);
  Tape<float> tape;
  float first = 0, last = 0;
  for (int step = 0; step <= 1500; ++step) {
    ps.zero_grad();
    tape.clear();
    Var<float> xv = tape.input({N, 1}, x.data(), false), yv = tape.input({N, 1}, y.data(), false);
    // [N,1] -> linear -> [N,H] -> relu -> linear -> [N,1]
    Var<float> h = relu(linear(xv, ps.var(tape, w1), ps.var(tape, b1)));
    Var<float> out = linear(h, ps.var(tape, w2), ps.var(tape, b2));
    Var<float> loss = mean(square(out - yv));  // mean squared error
    tape.backward(loss);
    adam.step();
    if (step == 0) first = loss.item();
    last = loss.item();
    if (step % 300 == 0) std::printf("step %4d  mse %.5f\n", step, double(loss.item()));
  }
  // A fit, not a memorised number: the loss must fall by two orders of magnitude.
  const bool ok = last < first / 100;
  std::printf("mse %.5f -> %.5f: %s\n", double(first), double(last), ok ? "fitted" : "NOT FITTED");
  return ok ? 0 : 1;
}
