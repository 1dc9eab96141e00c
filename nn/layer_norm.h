// LayerNorm over the last axis: PyTorch's nn.LayerNorm(d, eps=1e-5), biased variance, affine.
// Parameters "<name>.weight" (gamma, init 1) and "<name>.bias" (beta, init 0), both [d].
#pragma once
#include <string>

#include "core/ops.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct LayerNorm {
  int weight = -1, bias = -1;
  double eps = 1e-5;

  LayerNorm() = default;
  LayerNorm(ParamStore<T>& ps, const std::string& name, int64_t d) {
    weight = ps.add(name + ".weight", {d});
    bias = ps.add(name + ".bias", {d});
  }
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const { return layer_norm(x, c.p(weight), c.p(bias), eps); }
};

}  // namespace gxl
