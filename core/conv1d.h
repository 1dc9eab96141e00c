// conv1d: PyTorch's F.conv1d without padding or dilation, as one fused node with a paired backward.
// x [N, Cin, L], weight [Cout, Cin, K], bias [Cout] or an invalid Var -> [N, Cout, Lout],
// Lout = (L - K) / stride + 1 (floor). y[n, o, l] = b[o] + sum_{c, k} w[o, c, k] x[n, c, l*stride + k].
// Lowered to one gemm over an im2col buffer (kept on the tape for the weight gradient). Errors name the op
// and the shapes.
#pragma once
#include "core/tape.h"

namespace gxl {

template <class T>
Var<T> conv1d(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int stride = 1);

}  // namespace gxl
