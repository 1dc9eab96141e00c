// conv_transpose1d: PyTorch's F.conv_transpose1d without padding, output padding or dilation, as one fused
// node with a paired backward (the adjoint of conv1d with respect to its input).
// x [N, Cin, L], weight [Cin, Cout, K] (PyTorch's layout), bias [Cout] or an invalid Var -> [N, Cout, Lout],
// Lout = (L - 1) * stride + K. y[n, o, l*stride + k] += sum_c x[n, c, l] w[c, o, k], plus b[o].
#pragma once
#include "core/tape.h"

namespace gxl {

template <class T>
Var<T> conv_transpose1d(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int stride = 1);

}  // namespace gxl
