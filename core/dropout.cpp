// Inverted dropout with a seeded counter-based mask, regenerated in backward from the saved stream position.
#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
// The mask is not stored: iarg[0], iarg[1] = Rng seed and counter at the draw, farg[0] = p. dx += dy * scale.
template <class T>
void dropout_backward(Tape<T>& t, Node<T>& n) {
  const int64_t N = n.shape.numel();
  T* gx = t.grad_of(n.in[0]);
  Rng base(uint64_t(n.iarg[0]));
  base.counter = uint64_t(n.iarg[1]);
  const double p = n.farg[0];
  const T keep_scale = T(1.0 / (1.0 - p));
  const DropMask mask(base, p);
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) gx[i] += n.grad[i] * (mask.keep(uint64_t(i)) ? keep_scale : T(0));
}

}  // namespace

template <class T>
Var<T> dropout(const Var<T>& x, double p, Rng& rng, bool training) {
  GXL_CHECK(p >= 0.0 && p < 1.0, "dropout: p must be in [0, 1), got ", p);
  const int64_t N = x.numel();
  if (!training || p == 0.0) return x;
  Var<T> r = x.tape->make("dropout", x.shape(), {x}, dropout_backward<T>);
  Node<T>& n = r.tape->node(r);
  n.iarg[0] = int64_t(rng.seed);
  n.iarg[1] = int64_t(rng.counter);
  n.farg[0] = p;
  const T keep_scale = T(1.0 / (1.0 - p));
  const T* xv = x.data();
  T* y = r.data();
  const DropMask mask(rng, p);
  GXL_PARALLEL_FOR(N)
  for (int64_t i = 0; i < N; ++i) y[i] = xv[i] * (mask.keep(uint64_t(i)) ? keep_scale : T(0));
  rng.skip(uint64_t(N));
  return r;
}

template Var<float> dropout(const Var<float>&, double, Rng&, bool);
template Var<double> dropout(const Var<double>&, double, Rng&, bool);

}  // namespace gxl
