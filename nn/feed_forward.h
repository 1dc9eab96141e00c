// Position-wise feed-forward block with its post-LN, as Transformer-XL's PositionwiseFF:
//   out = LayerNorm(x + Dropout(CoreNet.3(Dropout(ReLU(CoreNet.0(x))))))
// Parameters: "<name>.CoreNet.0" Linear(d, d_inner), "<name>.CoreNet.3" Linear(d_inner, d),
// "<name>.layer_norm". Input and output [..., d].
#pragma once
#include <string>

#include "nn/layer_norm.h"
#include "nn/linear.h"

namespace gxl {

template <class T>
struct FeedForward {
  Linear<T> core0, core3;
  LayerNorm<T> norm;
  double dropout = 0;

  FeedForward() = default;
  FeedForward(ParamStore<T>& ps, const std::string& name, int64_t d, int64_t d_inner, double p)
      : core0(ps, name + ".CoreNet.0", d, d_inner, true),
        core3(ps, name + ".CoreNet.3", d_inner, d, true),
        norm(ps, name + ".layer_norm", d),
        dropout(p) {}

  Var<T> operator()(const Context<T>& c, const Var<T>& x) const {
    // fused: only the two outputs are stored, not the pre-activations or masks (same values, same stream)
    Var<T> h = linear_relu_dropout(x, c.p(core0.weight), c.p(core0.bias), dropout, c.rng, c.training);
    h = linear_dropout(h, c.p(core3.weight), c.p(core3.bias), dropout, c.rng, c.training);
    return norm(c, add(x, h));
  }
};

}  // namespace gxl
