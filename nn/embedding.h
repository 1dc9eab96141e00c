// Embedding: rows of a learned table, PyTorch's nn.Embedding(n, d). Parameter "<name>.weight" [n, d].
// Indices must lie in [0, n); a bad index is an error naming it.
#pragma once
#include <string>
#include <vector>

#include "core/ops.h"
#include "nn/context.h"

namespace gxl {

template <class T>
struct Embedding {
  int weight = -1;
  int64_t n = 0, d = 0;

  Embedding() = default;
  Embedding(ParamStore<T>& ps, const std::string& name, int64_t num, int64_t dim) : n(num), d(dim) {
    weight = ps.add(name + ".weight", {n, d});
  }
  // indices (N) -> [N, d]
  Var<T> operator()(const Context<T>& c, const std::vector<int64_t>& indices) const {
    return index_select(c.p(weight), indices);
  }
};

}  // namespace gxl
