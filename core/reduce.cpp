// sum and mean over chosen axes. The output (with kept axes of size 1) is a broadcast view of the input,
// so forward accumulates through broadcast strides and backward broadcasts the gradient back.
#include <algorithm>

#include "core/ops.h"

namespace gxl {

namespace {
struct ReduceState {
  int64_t mask;  // bit i set = axis i reduced
  double scale;  // 1 for sum, 1/count for mean
};

template <class T>
void reduce_backward(Tape<T>& t, Node<T>& n) {
  Node<T>& X = t.node(n.in[0]);
  T* gx = t.grad_of(n.in[0]);
  const ReduceState& st = Tape<T>::template saved<ReduceState>(n);
  const T scale = T(st.scale);
  Shape kept;  // output shape with reduced axes kept as 1
  kept.nd = X.shape.nd;
  for (int i = 0; i < kept.nd; ++i) kept.d[i] = (st.mask >> i) & 1 ? 1 : X.shape.d[i];
  int64_t sx[kMaxDims], so[kMaxDims];
  contiguous_strides(X.shape, sx);
  broadcast_strides(kept, X.shape, so);
  const T* g = n.grad;
  for_each_index(X.shape, sx, so, [&](int64_t, int64_t ix, int64_t io) { gx[ix] += g[io] * scale; });
}

template <class T>
Var<T> reduce(const char* name, const Var<T>& x, std::vector<int> axes, bool keepdim, bool is_mean) {
  const Shape& s = x.shape();
  int64_t mask = 0;
  if (axes.empty())
    for (int i = 0; i < s.nd; ++i) mask |= int64_t(1) << i;
  for (int a : axes) {
    int r = resolve_axis(name, a, s.nd);
    GXL_CHECK(!((mask >> r) & 1), name, ": axis ", a, " listed twice for shape ", s.str());
    mask |= int64_t(1) << r;
  }
  Shape kept, out;
  kept.nd = s.nd;
  int64_t count = 1;
  for (int i = 0; i < s.nd; ++i) {
    bool red = (mask >> i) & 1;
    kept.d[i] = red ? 1 : s.d[i];
    if (red) count *= s.d[i];
    if (!red || keepdim) out.d[out.nd++] = kept.d[i];
  }
  Var<T> r = x.tape->make(name, out, {x}, reduce_backward<T>);
  ReduceState& st = r.tape->template save<ReduceState>(r);
  st.mask = mask;
  st.scale = is_mean ? 1.0 / double(std::max<int64_t>(count, 1)) : 1.0;
  T* o = r.data();
  const int64_t No = out.numel();
  // Double accumulation keeps float sums of long rows accurate; scratch comes from the arena.
  double* acc = x.tape->template alloc<double>(No);
  std::fill(acc, acc + No, 0.0);
  int64_t sx[kMaxDims], so[kMaxDims];
  contiguous_strides(s, sx);
  broadcast_strides(kept, s, so);
  const T* xv = x.data();
  for_each_index(s, sx, so, [&](int64_t, int64_t ix, int64_t io) { acc[io] += double(xv[ix]); });
  for (int64_t i = 0; i < No; ++i) o[i] = T(acc[i] * st.scale);
  return r;
}
}  // namespace

template <class T>
Var<T> sum(const Var<T>& x, std::vector<int> axes, bool keepdim) {
  return reduce<T>("sum", x, std::move(axes), keepdim, false);
}
template <class T>
Var<T> mean(const Var<T>& x, std::vector<int> axes, bool keepdim) {
  return reduce<T>("mean", x, std::move(axes), keepdim, true);
}

template Var<float> sum(const Var<float>&, std::vector<int>, bool);
template Var<double> sum(const Var<double>&, std::vector<int>, bool);
template Var<float> mean(const Var<float>&, std::vector<int>, bool);
template Var<double> mean(const Var<double>&, std::vector<int>, bool);

}  // namespace gxl
