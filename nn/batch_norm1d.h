// BatchNorm1d: PyTorch's nn.BatchNorm1d(C, eps=1e-5, momentum=0.1) on [N, C] or [N, C, L].
// Parameters "<name>.weight" (init 1) and "<name>.bias" (init 0), [C]; buffers "<name>.running_mean" (init 0),
// "<name>.running_var" (init 1), [C], and "<name>.num_batches_tracked" [1] live in the same ParamStore so
// they load and save with the weights; no gradient reaches them, so the optimizer skips them.
// - Training (Context::training): normalises with the batch's statistics and updates the buffers:
//   running_mean = 0.9 running_mean + 0.1 mean, running_var = 0.9 running_var + 0.1 var * M / (M - 1)
//   (unbiased), num_batches_tracked += 1.
// - Eval: (x - running_mean) / sqrt(running_var + eps) * weight + bias.
#pragma once
#include <string>
#include <vector>

#include "core/batch_norm.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct BatchNorm1d {
  int weight = -1, bias = -1, running_mean = -1, running_var = -1, num_batches_tracked = -1;
  int64_t channels = 0;
  double eps = 1e-5, momentum = 0.1;

  BatchNorm1d() = default;
  BatchNorm1d(ParamStore<T>& ps, const std::string& name, int64_t c) : channels(c) {
    weight = ps.add(name + ".weight", {c});
    bias = ps.add(name + ".bias", {c});
    running_mean = ps.add(name + ".running_mean", {c});
    running_var = ps.add(name + ".running_var", {c});
    num_batches_tracked = ps.add(name + ".num_batches_tracked", {1});
  }
  // The initial values (after ParamStore::allocate, which zeroes).
  void reset(ParamStore<T>& ps) const {
    for (int64_t i = 0; i < channels; ++i) {
      ps.value(weight)[i] = T(1);
      ps.value(bias)[i] = T(0);
      ps.value(running_mean)[i] = T(0);
      ps.value(running_var)[i] = T(1);
    }
    ps.value(num_batches_tracked)[0] = T(0);
  }
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const {
    if (!c.training)
      return batch_norm_eval(x, c.params.value(running_mean), c.params.value(running_var), c.p(weight), c.p(bias), eps);
    std::vector<T> mean(static_cast<size_t>(channels)), var(static_cast<size_t>(channels));
    Var<T> y = batch_norm_train(x, c.p(weight), c.p(bias), eps, mean.data(), var.data());
    const Shape& s = x.shape();
    const double M = double(s[0]) * double(s.nd == 3 ? s[2] : 1);
    T *rm = c.params.value(running_mean), *rv = c.params.value(running_var);
    for (int64_t i = 0; i < channels; ++i) {
      rm[i] = T((1 - momentum) * double(rm[i]) + momentum * double(mean[size_t(i)]));
      rv[i] = T((1 - momentum) * double(rv[i]) + momentum * double(var[size_t(i)]) * M / (M - 1));
    }
    c.params.value(num_batches_tracked)[0] += T(1);
    return y;
  }
};

}  // namespace gxl
