// AdamW: torch.optim.AdamW (amsgrad off, foreach off) over every parameter of a ParamStore.
//
// Contract (docs/specs.md §7), per parameter tensor with state m = v = 0, step t = 0, on step():
//   skipped entirely if no gradient reached it since the last zero_grad() (store.touched(i) false):
//   no decay, no moment update, t unchanged - PyTorch's grad-is-None rule. Otherwise:
//   t += 1; theta *= 1 - lr*wd; m = b1*m + (1-b1)*g; v = b2*v + (1-b2)*g^2;
//   denom = sqrt(v)/sqrt(1-b2^t) + eps; theta -= lr/(1-b1^t) * m/denom.
// The per-tensor scalars are computed in double and rounded to T once, and the element arithmetic is
// done in T in PyTorch's order, so float results follow torch's float kernels (to rounding of FMA use).
// m and v are two contiguous blocks with the same layout (offsets) as the store's value block.
// clip_grad_norm is torch.nn.utils.clip_grad_norm_ (L2, over touched parameters): returns the
// pre-clip norm and scales gradients by max_norm/(norm+1e-6) when that is below 1 (a NaN/Inf norm
// poisons the gradients, as in torch with error_if_nonfinite=False).
// State (m, v, steps) can be exported and imported for checkpoints; a resumed run is bit-identical.
#pragma once
#include <cstdint>
#include <vector>

#include "core/param_store.h"

namespace gxl {

struct AdamWOptions {
  double lr = 1e-3;
  double beta1 = 0.9, beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 1e-2;
};

template <class T>
class AdamW {
 public:
  // The store must be allocated; it must outlive the optimizer and not be re-laid out.
  explicit AdamW(ParamStore<T>& store, AdamWOptions opt = {});

  void step();
  double clip_grad_norm(double max_norm);

  const AdamWOptions& options() const { return opt_; }
  void set_lr(double lr) { opt_.lr = lr; }
  ParamStore<T>& store() const { return store_; }

  // Per-parameter state (index as in the store).
  int64_t step_count(int i) const { return steps_[size_t(i)]; }
  T* exp_avg(int i) { return m_.data() + store_.entry(i).offset; }
  const T* exp_avg(int i) const { return m_.data() + store_.entry(i).offset; }
  T* exp_avg_sq(int i) { return v_.data() + store_.entry(i).offset; }
  const T* exp_avg_sq(int i) const { return v_.data() + store_.entry(i).offset; }
  void set_step_count(int i, int64_t t);  // t >= 0

  // Whole state in the store's layout (steps: one per parameter; m, v: store.numel() each).
  struct State {
    std::vector<int64_t> steps;
    std::vector<T> exp_avg, exp_avg_sq;
  };
  State export_state() const { return {steps_, m_, v_}; }
  void import_state(const State& s);  // throws if the sizes do not match this store

 private:
  ParamStore<T>& store_;
  AdamWOptions opt_;
  std::vector<int64_t> steps_;
  std::vector<T> m_, v_;
};

}  // namespace gxl
