// Conv1d: PyTorch's nn.Conv1d(in, out, k, stride) without padding. Parameters "<name>.weight" [out, in, k]
// and, with bias, "<name>.bias" [out]. Input [N, in, L] -> [N, out, (L - k) / stride + 1].
#pragma once
#include <string>

#include "core/conv1d.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct Conv1d {
  int weight = -1, bias = -1;
  int64_t in = 0, out = 0, kernel = 0;
  int stride = 1;

  Conv1d() = default;
  Conv1d(ParamStore<T>& ps, const std::string& name, int64_t in_ch, int64_t out_ch, int64_t k, int stride_ = 1,
         bool with_bias = true)
      : in(in_ch), out(out_ch), kernel(k), stride(stride_) {
    weight = ps.add(name + ".weight", {out, in, k});
    if (with_bias) bias = ps.add(name + ".bias", {out});
  }
  int64_t fan_in() const { return in * kernel; }  // PyTorch's default init: U(+-1/sqrt(fan_in))
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const {
    return conv1d(x, c.p(weight), bias >= 0 ? c.p(bias) : Var<T>{}, stride);
  }
};

}  // namespace gxl
