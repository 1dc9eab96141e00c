// Segment memory (docs/model-spec.md §4): per layer slot, the last mem_len inputs that layer attended over, per lane.
// Slots 0..n_self-1 hold the inputs of the self layers, then one slot per cross layer holds its key/value
// input c_j. Rows are right-aligned in a [B, mem_len, d] buffer; lane b holds count[b] valid rows. Values
// are copies (detached): no gradient flows into the past. Allocated once; updates allocate nothing.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "core/tape.h"

namespace gxl {

template <class T>
struct Memory {
  int64_t lanes = 0, mem_len = 0, d = 0;
  std::vector<std::vector<T>> slots;  // [slot][B * mem_len * d]
  std::vector<int64_t> count;         // valid rows per lane, same for every slot

  Memory() = default;
  Memory(int64_t B, int n_slots, int64_t mem_len_, int64_t d_model) { init(B, n_slots, mem_len_, d_model); }

  void init(int64_t B, int n_slots, int64_t mem_len_, int64_t d_model) {
    lanes = B;
    mem_len = mem_len_;
    d = d_model;
    slots.assign(size_t(n_slots), std::vector<T>(size_t(B * mem_len * d), T(0)));
    count.assign(size_t(B), 0);
    scratch_.assign(size_t(mem_len * d), T(0));
  }
  // A lane that starts a new file forgets everything.
  void reset_lane(int64_t b) { count[size_t(b)] = 0; }
  void reset() { std::fill(count.begin(), count.end(), 0); }
  int64_t held() const { return count.empty() ? 0 : *std::max_element(count.begin(), count.end()); }
  // first visible key per lane when M = held() rows are presented
  std::vector<int64_t> first_keys() const {
    std::vector<int64_t> f(count.size());
    const int64_t M = held();
    for (size_t b = 0; b < count.size(); ++b) f[b] = M - count[b];
    return f;
  }
  // The slot as a constant [B, M, d] leaf (M = held()): each lane's rows right-aligned, zeros before them.
  Var<T> view(Tape<T>& tape, int slot) const {
    if (held() == 0) return Var<T>{};
    return rows(tape, slots[size_t(slot)], d);
  }
  // Appends a segment's input x [B, Q, d] to a slot: keeps the last mem_len rows of [memory ; x] per lane.
  // Call for every slot, then advance(Q) once.
  void push(int slot, const Var<T>& x) {
    GXL_CHECK(x.shape().nd == 3 && x.shape()[0] == lanes && x.shape()[2] == d, "memory: segment input ",
              x.shape().str(), " does not match [", lanes, ", Q, ", d, "]");
    const int64_t Q = x.shape()[1];
    if (mem_len == 0) return;
    window(slots[size_t(slot)].data(), x.data(), Q, d);
  }
  void advance(int64_t Q) {
    for (auto& c : count) c = std::min(c + Q, mem_len);
  }

 private:
  std::vector<T> scratch_;

  Var<T> rows(Tape<T>& tape, const std::vector<T>& buf, int64_t w) const {
    const int64_t M = held();
    Var<T> v = tape.zeros({lanes, M, w});
    for (int64_t b = 0; b < lanes; ++b) {
      const int64_t n = count[size_t(b)];
      std::memcpy(v.data() + (b * M + (M - n)) * w, buf.data() + (b * mem_len + mem_len - n) * w,
                  sizeof(T) * size_t(n * w));
    }
    return v;
  }
  // buf [B, mem_len, w] per lane := last mem_len rows of [held rows ; x rows], x [B, Q, w].
  void window(T* all, const T* x, int64_t Q, int64_t w) {
    for (int64_t b = 0; b < lanes; ++b) {
      const int64_t n = count[size_t(b)];
      const int64_t take_new = std::min(Q, mem_len), keep_old = std::min(n, mem_len - take_new);
      T* buf = all + b * mem_len * w;
      // old rows [mem_len - keep_old, mem_len) move to the front of the new window
      std::memcpy(scratch_.data(), buf + (mem_len - keep_old) * w, sizeof(T) * size_t(keep_old * w));
      std::memcpy(scratch_.data() + keep_old * w, x + (b * Q + Q - take_new) * w, sizeof(T) * size_t(take_new * w));
      const int64_t total = keep_old + take_new;
      std::memcpy(buf + (mem_len - total) * w, scratch_.data(), sizeof(T) * size_t(total * w));
    }
  }
};

}  // namespace gxl
