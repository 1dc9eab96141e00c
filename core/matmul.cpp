// matmul: 2-D and batched, with transpose flags; forward and both backward products through gemm().
#include "core/gemm.h"
#include "core/ops.h"

namespace gxl {

namespace {
struct MatmulState {
  bool ta, tb;
  bool shared;  // b is 2-D and reused for every batch entry
  int64_t batch, M, N, K;
};

// C = op(A) op(B). With dC known:
//   d op(A) = dC op(B)^T,  d op(B) = op(A)^T dC, then transposed back when the flag was set.
template <class T>
void matmul_backward(Tape<T>& t, Node<T>& n) {
  const MatmulState& st = Tape<T>::template saved<MatmulState>(n);
  const bool ta = st.ta, tb = st.tb, shared = st.shared;
  const int64_t batch = st.batch, M = st.M, N = st.N, K = st.K;
  Node<T>& A = t.node(n.in[0]);
  Node<T>& B = t.node(n.in[1]);
  const int64_t lda = ta ? M : K, ldb = tb ? K : N;
  const T* g = n.grad;
  if (A.requires_grad) {
    T* ga = t.grad_of(n.in[0]);
    if (shared && !ta) {  // fold the batch into rows: one big product
      if (!tb)
        gemm<T>(false, true, batch * M, K, N, 1, g, N, B.val, ldb, 1, ga, K);  // dA = dC B^T
      else
        gemm<T>(false, false, batch * M, K, N, 1, g, N, B.val, ldb, 1, ga, K);  // dA = dC B
    } else {
      for (int64_t b = 0; b < batch; ++b) {
        const T* Bb = B.val + (shared ? 0 : b * K * N);
        const T* gb = g + b * M * N;
        T* gab = ga + b * M * K;
        if (!ta && !tb) gemm<T>(false, true, M, K, N, 1, gb, N, Bb, ldb, 1, gab, lda);  // dA = dC B^T
        if (!ta && tb) gemm<T>(false, false, M, K, N, 1, gb, N, Bb, ldb, 1, gab, lda);  // dA = dC B
        if (ta && !tb) gemm<T>(false, true, K, M, N, 1, Bb, ldb, gb, N, 1, gab, lda);   // dA = B dC^T
        if (ta && tb) gemm<T>(true, true, K, M, N, 1, Bb, ldb, gb, N, 1, gab, lda);     // dA = B^T dC^T
      }
    }
  }
  if (B.requires_grad) {
    T* gbm = t.grad_of(n.in[1]);
    if (shared && !ta) {  // sum over the batch is a sum over the folded rows
      if (!tb)
        gemm<T>(true, false, K, N, batch * M, 1, A.val, K, g, N, 1, gbm, ldb);  // dB = A^T dC
      else
        gemm<T>(true, false, N, K, batch * M, 1, g, N, A.val, K, 1, gbm, ldb);  // dB = dC^T A
    } else {
      for (int64_t b = 0; b < batch; ++b) {
        const T* Ab = A.val + b * M * K;
        const T* gb = g + b * M * N;
        T* gbb = gbm + (shared ? 0 : b * K * N);
        if (!ta && !tb) gemm<T>(true, false, K, N, M, 1, Ab, lda, gb, N, 1, gbb, ldb);  // dB = A^T dC
        if (!ta && tb) gemm<T>(true, false, N, K, M, 1, gb, N, Ab, lda, 1, gbb, ldb);   // dB = dC^T A
        if (ta && !tb) gemm<T>(false, false, K, N, M, 1, Ab, lda, gb, N, 1, gbb, ldb);  // dB = A dC
        if (ta && tb) gemm<T>(true, true, N, K, M, 1, gb, N, Ab, lda, 1, gbb, ldb);     // dB = dC^T A^T
      }
    }
  }
}
}  // namespace

template <class T>
Var<T> matmul(const Var<T>& a, const Var<T>& b, bool ta, bool tb) {
  const Shape &sa = a.shape(), &sb = b.shape();
  GXL_CHECK(a.tape == b.tape, "matmul: operands live on different tapes");
  GXL_CHECK(sa.nd >= 2 && sb.nd >= 2, "matmul: operands must be at least 2-D, got ", sa.str(), " and ", sb.str());
  const int64_t M = ta ? sa.d[sa.nd - 1] : sa.d[sa.nd - 2];
  const int64_t Ka = ta ? sa.d[sa.nd - 2] : sa.d[sa.nd - 1];
  const int64_t Kb = tb ? sb.d[sb.nd - 1] : sb.d[sb.nd - 2];
  const int64_t N = tb ? sb.d[sb.nd - 2] : sb.d[sb.nd - 1];
  GXL_CHECK(Ka == Kb, "matmul: inner dimensions differ: ", sa.str(), (ta ? "^T" : ""), " x ", sb.str(),
            (tb ? "^T" : ""), " (", Ka, " vs ", Kb, ")");
  const bool shared = sb.nd == 2;
  int64_t batch = 1;
  for (int i = 0; i < sa.nd - 2; ++i) batch *= sa.d[i];
  if (!shared) {
    GXL_CHECK(sb.nd == sa.nd, "matmul: batch axes of ", sa.str(), " and ", sb.str(), " differ");
    for (int i = 0; i < sa.nd - 2; ++i)
      GXL_CHECK(sa.d[i] == sb.d[i], "matmul: batch axes of ", sa.str(), " and ", sb.str(), " differ");
  }
  Shape out = sa;
  out.d[out.nd - 2] = M;
  out.d[out.nd - 1] = N;
  Var<T> r = a.tape->make("matmul", out, {a, b}, matmul_backward<T>);
  r.tape->template save<MatmulState>(r) = MatmulState{ta, tb, shared, batch, M, N, Ka};
  const int64_t lda = ta ? M : Ka, ldb = tb ? Ka : N;
  if (shared && !ta) {
    gemm<T>(false, tb, batch * M, N, Ka, 1, a.data(), lda, b.data(), ldb, 0, r.data(), N);
  } else {
    for (int64_t k = 0; k < batch; ++k)
      gemm<T>(ta, tb, M, N, Ka, 1, a.data() + k * M * Ka, lda, b.data() + (shared ? 0 : k * Ka * N), ldb, 0,
              r.data() + k * M * N, N);
  }
  return r;
}

template Var<float> matmul(const Var<float>&, const Var<float>&, bool, bool);
template Var<double> matmul(const Var<double>&, const Var<double>&, bool, bool);

}  // namespace gxl
