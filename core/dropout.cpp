// Inverted dropout with a seeded counter-based mask, regenerated in backward from the saved stream position.
#include "core/ops.h"
#include "core/parallel.h"

namespace gxl {

namespace {
// The mask is not stored, only the stream position it was drawn from.
struct DropoutState {
  uint64_t seed, counter;  // the Rng at the draw
  double p;
};

// dx += dy * scale, with scale in {0, 1/(1-p)} from the regenerated mask.
template <class T>
void dropout_backward(Tape<T>& t, Node<T>& n) {
  const int64_t N = n.shape.numel();
  T* gx = t.grad_of(n.in[0]);
  const DropoutState& st = Tape<T>::template saved<DropoutState>(n);
  Rng base(st.seed);
  base.counter = st.counter;
  const double p = st.p;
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
  DropoutState& st = r.tape->template save<DropoutState>(r);
  st.seed = rng.seed;
  st.counter = rng.counter;
  st.p = p;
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
