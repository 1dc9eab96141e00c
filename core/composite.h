// Composite versions of the fused kernels, built only from primitive ops. They are the test oracles for
// softmax, layer_norm, linear and dropout, and the readable definition of what the fused code computes.
#pragma once
#include "core/ops.h"

namespace gxl::composite {

// exp(x + mask - max) / sum(...): the max is a constant (no gradient), which softmax is invariant to.
template <class T>
Var<T> softmax(const Var<T>& x, const Var<T>* mask = nullptr);
// (x - mean) / sqrt(mean((x - mean)^2) + eps) * gamma + beta.
template <class T>
Var<T> layer_norm(const Var<T>& x, const Var<T>& gamma, const Var<T>& beta, double eps = 1e-5);
// matmul(x, W^T) + b.
template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& weight, const Var<T>& bias);
// x * mask / (1 - p) with the same mask draw as gxl::dropout.
template <class T>
Var<T> dropout(const Var<T>& x, double p, Rng& rng, bool training);

}  // namespace gxl::composite
