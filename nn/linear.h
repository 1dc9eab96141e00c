// Linear: y = x W^T + b, PyTorch's nn.Linear(in, out). Parameters "<name>.weight" [out, in] and, with bias,
// "<name>.bias" [out]. Input [..., in] -> output [..., out].
#pragma once
#include <string>

#include "core/ops.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct Linear {
  int weight = -1, bias = -1;
  int64_t in = 0, out = 0;

  Linear() = default;
  Linear(ParamStore<T>& ps, const std::string& name, int64_t in_features, int64_t out_features, bool with_bias)
      : in(in_features), out(out_features) {
    weight = ps.add(name + ".weight", {out, in});
    if (with_bias) bias = ps.add(name + ".bias", {out});
  }
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const {
    return linear(x, c.p(weight), bias >= 0 ? c.p(bias) : Var<T>{});
  }
};

}  // namespace gxl
