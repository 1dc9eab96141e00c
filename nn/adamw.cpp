#include "nn/adamw.h"

#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace gxl {

template <class T>
AdamW<T>::AdamW(ParamStore<T>& store, AdamWOptions opt) : store_(store), opt_(opt) {
  GXL_CHECK(store.allocated(), "AdamW: the parameter store must be allocated first");
  GXL_CHECK(opt.lr >= 0, "AdamW: lr must be >= 0, got ", opt.lr);
  GXL_CHECK(opt.beta1 >= 0 && opt.beta1 < 1, "AdamW: beta1 must be in [0, 1), got ", opt.beta1);
  GXL_CHECK(opt.beta2 >= 0 && opt.beta2 < 1, "AdamW: beta2 must be in [0, 1), got ", opt.beta2);
  GXL_CHECK(opt.eps >= 0, "AdamW: eps must be >= 0, got ", opt.eps);
  GXL_CHECK(opt.weight_decay >= 0, "AdamW: weight_decay must be >= 0, got ", opt.weight_decay);
  steps_.assign(size_t(store.size()), 0);
  m_.assign(size_t(store.numel()), T(0));
  v_.assign(size_t(store.numel()), T(0));
}

template <class T>
void AdamW<T>::step() {
  const double lr = opt_.lr, b1 = opt_.beta1, b2 = opt_.beta2;
  for (int i = 0; i < store_.size(); ++i) {
    if (!store_.touched(i)) continue;
    const int64_t t = ++steps_[size_t(i)];
    // Per-tensor scalars in double, as PyTorch computes them in Python, then rounded once to T.
    const T decay = T(1.0 - lr * opt_.weight_decay);
    const T tb1 = T(b1), tb2 = T(b2), ob1 = T(1.0 - b1), ob2 = T(1.0 - b2);
    const T bc2_sqrt = T(std::sqrt(1.0 - std::pow(b2, double(t))));
    const T neg_step = T(-(lr / (1.0 - std::pow(b1, double(t)))));
    const T eps = T(opt_.eps);
    const int64_t n = store_.entry(i).shape.numel();
    T* p = store_.value(i);
    const T* g = store_.grad(i);
    T* m = exp_avg(i);
    T* v = exp_avg_sq(i);
    // p, g, m, v: [n]. One fused pass in torch's operation order (mul_, add_, addcmul_, addcdiv_).
    GXL_PARALLEL_FOR(n)
    for (int64_t k = 0; k < n; ++k) {
      const T gk = g[k];
      const T pk = p[k] * decay;
      const T mk = m[k] * tb1 + ob1 * gk;
      const T vk = v[k] * tb2 + ob2 * gk * gk;
      const T denom = std::sqrt(vk) / bc2_sqrt + eps;
      m[k] = mk;
      v[k] = vk;
      p[k] = pk + neg_step * mk / denom;
    }
  }
}

template <class T>
double AdamW<T>::clip_grad_norm(double max_norm) {
  double sq = 0;
  for (int i = 0; i < store_.size(); ++i) {
    if (!store_.touched(i)) continue;
    const int64_t n = store_.entry(i).shape.numel();
    const T* g = store_.grad(i);
    double s = 0;
    // g: [n]; accumulated in double so a large model's norm does not lose the small tensors.
#pragma omp parallel for reduction(+ : s) schedule(static) if (n >= ::gxl::kParallelMinWork)
    for (int64_t k = 0; k < n; ++k) s += double(g[k]) * double(g[k]);
    sq += s;
  }
  const double norm = std::sqrt(sq);
  const double coef = max_norm / (norm + 1e-6);
  // !(coef >= 1) is also true for NaN: torch multiplies by clamp(NaN, max=1) = NaN too.
  if (!(coef >= 1.0)) {
    const T c = T(coef);
    for (int i = 0; i < store_.size(); ++i) {
      if (!store_.touched(i)) continue;
      const int64_t n = store_.entry(i).shape.numel();
      T* g = store_.grad(i);
      GXL_PARALLEL_FOR(n)
      for (int64_t k = 0; k < n; ++k) g[k] *= c;
    }
  }
  return norm;
}

template <class T>
void AdamW<T>::set_step_count(int i, int64_t t) {
  GXL_CHECK(i >= 0 && i < store_.size(), "AdamW: parameter index ", i, " out of range [0, ", store_.size(), ")");
  GXL_CHECK(t >= 0, "AdamW: step count of '", store_.entry(i).name, "' must be >= 0, got ", t);
  steps_[size_t(i)] = t;
}

template <class T>
void AdamW<T>::import_state(const State& s) {
  GXL_CHECK(s.steps.size() == steps_.size(), "AdamW: state has ", s.steps.size(), " step counts, store has ",
            steps_.size(), " parameters");
  GXL_CHECK(s.exp_avg.size() == m_.size() && s.exp_avg_sq.size() == v_.size(), "AdamW: state moments hold ",
            s.exp_avg.size(), " / ", s.exp_avg_sq.size(), " values, store has ", m_.size());
  for (size_t i = 0; i < s.steps.size(); ++i)
    GXL_CHECK(s.steps[i] >= 0, "AdamW: step count of '", store_.entry(int(i)).name, "' must be >= 0");
  steps_ = s.steps;
  m_ = s.exp_avg;
  v_ = s.exp_avg_sq;
}

template class AdamW<float>;
template class AdamW<double>;

}  // namespace gxl
