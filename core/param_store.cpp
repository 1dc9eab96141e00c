#include "core/param_store.h"

#include <algorithm>

namespace gxl {

template <class T>
int ParamStore<T>::add(const std::string& name, const Shape& shape) {
  GXL_CHECK(!allocated_, "ParamStore: add('", name, "') after allocate()");
  GXL_CHECK(find(name) < 0, "ParamStore: duplicate parameter '", name, "'");
  // 16-element alignment keeps every tensor on a 64-byte boundary for float.
  int64_t off = (total_ + 15) / 16 * 16;
  entries_.push_back({name, shape, off});
  total_ = off + shape.numel();
  return int(entries_.size() - 1);
}

template <class T>
void ParamStore<T>::allocate() {
  GXL_CHECK(!allocated_, "ParamStore: allocate() called twice");
  values_.assign(size_t(total_), T(0));
  touched_.assign(entries_.size(), 0);
  allocated_ = true;
}

template <class T>
T* ParamStore<T>::grads() {
  GXL_CHECK(allocated_, "ParamStore: gradients before allocate()");
  if (grads_.empty()) grads_.assign(size_t(total_), T(0));
  return grads_.data();
}

template <class T>
int ParamStore<T>::find(const std::string& name) const {
  for (size_t i = 0; i < entries_.size(); ++i)
    if (entries_[i].name == name) return int(i);
  return -1;
}

template <class T>
void ParamStore<T>::zero_grad() {
  std::fill(grads_.begin(), grads_.end(), T(0));  // nothing to clear if never allocated
  std::fill(touched_.begin(), touched_.end(), 0);
}

template <class T>
Var<T> ParamStore<T>::var(Tape<T>& tape, int i) {
  GXL_CHECK(allocated_, "ParamStore: var() before allocate()");
  static_assert(sizeof(bool) == sizeof(char));
  T* g = tape.grad_enabled() ? grad(i) : nullptr;  // no-grad: the tape ignores the gradient, so do not allocate it
  return tape.param(value(i), g, entries_[size_t(i)].shape, reinterpret_cast<bool*>(&touched_[size_t(i)]),
                    entries_[size_t(i)].name.c_str());
}

template class ParamStore<float>;
template class ParamStore<double>;

}  // namespace gxl
