// LeakyReLU: PyTorch's nn.LeakyReLU(slope). No parameters; any shape. Note nn.LeakyReLU(True) means slope 1.
#pragma once
#include "core/leaky_relu.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct LeakyReLU {
  double slope = 0.01;
  Var<T> operator()(const Context<T>& c, const Var<T>& x) const { return leaky_relu(x, slope); }
};

}  // namespace gxl
