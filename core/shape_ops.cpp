// reshape, permute/transpose, narrow, concat, index_select. All but reshape copy: tensors are immutable
// once made, so a copy is the simplest way to keep every op's backward local.
#include <algorithm>
#include <cstring>

#include "core/ops.h"

namespace gxl {

namespace {
struct PermuteState {
  int perm[kMaxDims];  // output axis i is input axis perm[i]
};
struct NarrowState {
  int axis;
  int64_t start;
};
struct ConcatState {
  int axis;
};
struct IndexSelectState {
  const int64_t* idx;  // [rows], in the arena
};

// reshape: same buffer, new shape. Backward: gx += g (same element order).
template <class T>
void reshape_backward(Tape<T>& t, Node<T>& n) {
  T* gx = t.grad_of(n.in[0]);
  const int64_t N = n.shape.numel();
  for (int64_t i = 0; i < N; ++i) gx[i] += n.grad[i];
}

// permute: out index walks the input with permuted strides; backward scatters back the same way.
template <class T>
void permute_backward(Tape<T>& t, Node<T>& n) {
  Node<T>& X = t.node(n.in[0]);
  T* gx = t.grad_of(n.in[0]);
  int64_t sx[kMaxDims], sp[kMaxDims], so[kMaxDims] = {};
  contiguous_strides(X.shape, sx);
  const PermuteState& st = Tape<T>::template saved<PermuteState>(n);
  for (int i = 0; i < n.shape.nd; ++i) sp[i] = sx[st.perm[i]];
  for_each_index(n.shape, sp, so, [&](int64_t o, int64_t ix, int64_t) { gx[ix] += n.grad[o]; });
}

// narrow: a block copy per outer index.
template <class T>
void narrow_backward(Tape<T>& t, Node<T>& n) {
  Node<T>& X = t.node(n.in[0]);
  T* gx = t.grad_of(n.in[0]);
  const NarrowState& st = Tape<T>::template saved<NarrowState>(n);
  const int axis = st.axis;
  const int64_t start = st.start, len = n.shape.d[axis], full = X.shape.d[axis];
  int64_t inner = 1, outer = 1;
  for (int i = axis + 1; i < X.shape.nd; ++i) inner *= X.shape.d[i];
  for (int i = 0; i < axis; ++i) outer *= X.shape.d[i];
  for (int64_t o = 0; o < outer; ++o) {
    const T* g = n.grad + o * len * inner;
    T* dst = gx + (o * full + start) * inner;
    for (int64_t k = 0; k < len * inner; ++k) dst[k] += g[k];
  }
}

// concat: each input's gradient is its slab of the output gradient.
template <class T>
void concat_backward(Tape<T>& t, Node<T>& n) {
  const int axis = Tape<T>::template saved<ConcatState>(n).axis;
  int64_t inner = 1, outer = 1;
  for (int i = axis + 1; i < n.shape.nd; ++i) inner *= n.shape.d[i];
  for (int i = 0; i < axis; ++i) outer *= n.shape.d[i];
  const int64_t total = n.shape.d[axis];
  int64_t off = 0;
  for (int k = 0; k < n.n_in; ++k) {
    Node<T>& X = t.node(n.in[k]);
    const int64_t len = X.shape.d[axis];
    if (X.requires_grad) {
      T* gx = t.grad_of(n.in[k]);
      for (int64_t o = 0; o < outer; ++o) {
        const T* g = n.grad + (o * total + off) * inner;
        T* dst = gx + o * len * inner;
        for (int64_t e = 0; e < len * inner; ++e) dst[e] += g[e];
      }
    }
    off += len;
  }
}

// index_select: backward scatter-adds each output row into its table row.
template <class T>
void index_select_backward(Tape<T>& t, Node<T>& n) {
  T* gt = t.grad_of(n.in[0]);
  const int64_t* idx = Tape<T>::template saved<IndexSelectState>(n).idx;
  const int64_t rows = n.shape.d[0], D = n.shape.d[1];
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t e = 0; e < D; ++e) gt[idx[r] * D + e] += n.grad[r * D + e];
}
}  // namespace

template <class T>
Var<T> reshape(const Var<T>& x, const Shape& s) {
  Shape out = s;
  int infer = -1;
  int64_t known = 1;
  for (int i = 0; i < out.nd; ++i) {
    if (out.d[i] == -1) {
      GXL_CHECK(infer < 0, "reshape: more than one -1 in ", s.str());
      infer = i;
    } else {
      known *= out.d[i];
    }
  }
  if (infer >= 0) {
    GXL_CHECK(known > 0 && x.numel() % known == 0, "reshape: cannot infer -1 reshaping ", x.shape().str(), " to ",
              s.str());
    out.d[infer] = x.numel() / known;
  }
  GXL_CHECK(out.numel() == x.numel(), "reshape: ", x.shape().str(), " (", x.numel(), " elements) cannot become ",
            s.str(), " (", out.numel(), ")");
  Var<T> r = x.tape->make("reshape", out, {x}, reshape_backward<T>);
  std::memcpy(r.data(), x.data(), sizeof(T) * size_t(x.numel()));
  return r;
}

template <class T>
Var<T> permute(const Var<T>& x, const std::vector<int>& perm) {
  const Shape& s = x.shape();
  GXL_CHECK(int(perm.size()) == s.nd, "permute: ", perm.size(), " axes given for shape ", s.str());
  Shape out;
  out.nd = s.nd;
  bool seen[kMaxDims] = {};
  int p[kMaxDims];
  for (int i = 0; i < s.nd; ++i) {
    p[i] = resolve_axis("permute", perm[size_t(i)], s.nd);
    GXL_CHECK(!seen[p[i]], "permute: axis ", perm[size_t(i)], " repeated for shape ", s.str());
    seen[p[i]] = true;
    out.d[i] = s.d[p[i]];
  }
  Var<T> r = x.tape->make("permute", out, {x}, permute_backward<T>);
  PermuteState& st = r.tape->template save<PermuteState>(r);
  for (int i = 0; i < s.nd; ++i) st.perm[i] = p[i];
  int64_t sx[kMaxDims], sp[kMaxDims], so[kMaxDims] = {};
  contiguous_strides(s, sx);
  for (int i = 0; i < s.nd; ++i) sp[i] = sx[p[i]];
  const T* xv = x.data();
  T* o = r.data();
  for_each_index(out, sp, so, [&](int64_t oi, int64_t ix, int64_t) { o[oi] = xv[ix]; });
  return r;
}

template <class T>
Var<T> transpose(const Var<T>& x, int a0, int a1) {
  const int nd = x.shape().nd;
  std::vector<int> perm(static_cast<size_t>(nd));
  for (int i = 0; i < nd; ++i) perm[size_t(i)] = i;
  std::swap(perm[size_t(resolve_axis("transpose", a0, nd))], perm[size_t(resolve_axis("transpose", a1, nd))]);
  return permute(x, perm);
}

template <class T>
Var<T> narrow(const Var<T>& x, int axis, int64_t start, int64_t len) {
  const Shape& s = x.shape();
  const int ax = resolve_axis("narrow", axis, s.nd);
  GXL_CHECK(start >= 0 && len >= 0 && start + len <= s.d[ax], "narrow: range [", start, ", ", start + len,
            ") out of bounds for axis ", axis, " of shape ", s.str());
  Shape out = s;
  out.d[ax] = len;
  Var<T> r = x.tape->make("narrow", out, {x}, narrow_backward<T>);
  r.tape->template save<NarrowState>(r) = NarrowState{ax, start};
  int64_t inner = 1, outer = 1;
  for (int i = ax + 1; i < s.nd; ++i) inner *= s.d[i];
  for (int i = 0; i < ax; ++i) outer *= s.d[i];
  for (int64_t o = 0; o < outer; ++o)
    std::memcpy(r.data() + o * len * inner, x.data() + (o * s.d[ax] + start) * inner, sizeof(T) * size_t(len * inner));
  return r;
}

template <class T>
Var<T> concat(const std::vector<Var<T>>& xs, int axis) {
  GXL_CHECK(!xs.empty(), "concat: no inputs");
  const Shape& s0 = xs[0].shape();
  const int ax = resolve_axis("concat", axis, s0.nd);
  Shape out = s0;
  out.d[ax] = 0;
  for (const auto& x : xs) {
    const Shape& s = x.shape();
    GXL_CHECK(x.tape == xs[0].tape, "concat: inputs live on different tapes");
    bool ok = s.nd == s0.nd;
    for (int i = 0; ok && i < s.nd; ++i) ok = i == ax || s.d[i] == s0.d[i];
    GXL_CHECK(ok, "concat: shape ", s.str(), " does not match ", s0.str(), " outside axis ", axis);
    out.d[ax] += s.d[ax];
  }
  Var<T> r = xs[0].tape->make("concat", out, xs.data(), int(xs.size()), concat_backward<T>);
  r.tape->template save<ConcatState>(r).axis = ax;
  int64_t inner = 1, outer = 1;
  for (int i = ax + 1; i < s0.nd; ++i) inner *= s0.d[i];
  for (int i = 0; i < ax; ++i) outer *= s0.d[i];
  int64_t off = 0;
  for (const auto& x : xs) {
    const int64_t len = x.shape().d[ax];
    for (int64_t o = 0; o < outer; ++o)
      std::memcpy(r.data() + (o * out.d[ax] + off) * inner, x.data() + o * len * inner,
                  sizeof(T) * size_t(len * inner));
    off += len;
  }
  return r;
}

template <class T>
Var<T> index_select(const Var<T>& table, const std::vector<int64_t>& indices) {
  const Shape& s = table.shape();
  GXL_CHECK(s.nd == 2, "index_select: table must be 2-D [V, D], got ", s.str());
  const int64_t V = s.d[0], D = s.d[1], n = int64_t(indices.size());
  Var<T> r = table.tape->make("index_select", Shape{n, D}, {table}, index_select_backward<T>);
  int64_t* idx = r.tape->template alloc<int64_t>(n);
  for (int64_t i = 0; i < n; ++i) {
    GXL_CHECK(indices[size_t(i)] >= 0 && indices[size_t(i)] < V, "index_select: index ", indices[size_t(i)],
              " at position ", i, " out of range for a table of ", V, " rows");
    idx[i] = indices[size_t(i)];
    std::memcpy(r.data() + i * D, table.data() + idx[i] * D, sizeof(T) * size_t(D));
  }
  r.tape->template save<IndexSelectState>(r).idx = idx;
  return r;
}

#define GXL_INSTANTIATE(T)                                         \
  template Var<T> reshape(const Var<T>&, const Shape&);            \
  template Var<T> permute(const Var<T>&, const std::vector<int>&); \
  template Var<T> transpose(const Var<T>&, int, int);              \
  template Var<T> narrow(const Var<T>&, int, int64_t, int64_t);    \
  template Var<T> concat(const std::vector<Var<T>>&, int);         \
  template Var<T> index_select(const Var<T>&, const std::vector<int64_t>&);
GXL_INSTANTIATE(float)
GXL_INSTANTIATE(double)

}  // namespace gxl
