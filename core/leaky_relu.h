// leaky_relu: y = x for x > 0, slope * x otherwise (PyTorch's F.leaky_relu; slope 1 is the identity, which the
// GENEA FGD encoder's nn.LeakyReLU(True) is). Any shape; one node with a paired backward.
#pragma once
#include "core/tape.h"

namespace gxl {

template <class T>
Var<T> leaky_relu(const Var<T>& x, double slope);

}  // namespace gxl
