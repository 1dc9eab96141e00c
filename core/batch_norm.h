// Batch normalisation, PyTorch's F.batch_norm on [N, C] or [N, C, L], per channel c over n (and l), as fused
// nodes with paired backwards.
// - batch_norm_train: y = (x - mu_c) / sqrt(var_c + eps) * w_c + b_c with the batch's mean and BIASED variance;
//   the batch statistics are written to batch_mean / batch_var [C] (biased), so the layer can update its
//   running statistics (PyTorch stores the unbiased variance there).
// - batch_norm_eval: the same with given running statistics, which are constants (no gradient).
// weight and bias are [C]. Errors name the op and the shapes.
#pragma once
#include "core/tape.h"

namespace gxl {

template <class T>
Var<T> batch_norm_train(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double eps, T* batch_mean,
                        T* batch_var);
template <class T>
Var<T> batch_norm_eval(const Var<T>& x, const T* running_mean, const T* running_var, const Var<T>& weight,
                       const Var<T>& bias, double eps);

}  // namespace gxl
