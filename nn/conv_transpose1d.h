// ConvTranspose1d: PyTorch's nn.ConvTranspose1d(in, out, k, stride) without padding. Parameters
// "<name>.weight" [in, out, k] (PyTorch's layout) and, with bias, "<name>.bias" [out].
// Input [N, in, L] -> [N, out, (L - 1) * stride + k].
#pragma once
#include <string>

#include "core/conv_transpose1d.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct ConvTranspose1d {
  int weight = -1, bias = -1;
  int64_t in = 0, out = 0, kernel = 0;
  int stride = 1;

  ConvTranspose1d() = default;
  ConvTranspose1d(ParamStore<T>& ps, const std::string& name, int64_t in_ch, int64_t out_ch, int64_t k, int stride_ = 1,
                  bool with_bias = true)
      : in(in_ch), out(out_ch), kernel(k), stride(stride_) {
    weight = ps.add(name + ".weight", {in, out, k});
    if (with_bias) bias = ps.add(name + ".bias", {out});
  }
  int64_t fan_in() const { return out * kernel; }  // PyTorch computes it from weight.size(1) * k
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const {
    return conv_transpose1d(x, c.p(weight), bias >= 0 ? c.p(bias) : Var<T>{}, stride);
  }
};

}  // namespace gxl
