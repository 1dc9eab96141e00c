// ParamStore: every parameter of a model in one contiguous value block and one contiguous gradient block.
// Contract: add() all parameters first, then allocate(); pointers are stable from then on. The gradient block
// is allocated (zeroed) on first use: grad(), grads(), or var() on a tape that records gradients. Inference
// under no-grad never pays for it (334 MB at the paper config). Gradients
// accumulate across backward passes until zero_grad(). A parameter that no gradient reached since the
// last zero_grad() is "untouched", and AdamW skips it (PyTorch's grad-is-None rule).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "core/shape.h"
#include "core/tape.h"

namespace gxl {

template <class T>
class ParamStore {
 public:
  struct Entry {
    std::string name;  // PyTorch state_dict key, e.g. "encoder_layers.0.dec_attn.qkv_net.weight"
    Shape shape;
    int64_t offset;
  };

  int add(const std::string& name, const Shape& shape);
  void allocate();
  bool allocated() const { return allocated_; }

  int size() const { return int(entries_.size()); }
  int64_t numel() const { return total_; }
  const Entry& entry(int i) const { return entries_[size_t(i)]; }
  int find(const std::string& name) const;  // -1 if absent
  T* value(int i) { return values_.data() + entries_[size_t(i)].offset; }
  const T* value(int i) const { return values_.data() + entries_[size_t(i)].offset; }
  T* grad(int i) { return grads() + entries_[size_t(i)].offset; }
  bool touched(int i) const { return touched_[size_t(i)] != 0; }

  T* values() { return values_.data(); }
  T* grads();
  bool grads_allocated() const { return !grads_.empty() || total_ == 0; }
  void zero_grad();

  // The parameter as a leaf of the tape; its gradient accumulates straight into this store.
  Var<T> var(Tape<T>& tape, int i);

 private:
  std::vector<Entry> entries_;
  std::vector<T> values_, grads_;
  std::vector<char> touched_;  // char, not bool: the tape takes a bool* into it
  int64_t total_ = 0;
  bool allocated_ = false;
};

}  // namespace gxl
