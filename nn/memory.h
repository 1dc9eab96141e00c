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
    kv_width = 0;
    kv.clear();
    kv_ok.clear();
    rk.clear();
    rk_keys.clear();
  }
  // A lane that starts a new file forgets everything.
  void reset_lane(int64_t b) { count[size_t(b)] = 0; }
  void reset() {
    std::fill(count.begin(), count.end(), 0);
    std::fill(kv_ok.begin(), kv_ok.end(), 1);  // nothing held: the (empty) k/v match again
  }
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
  // Call for every slot, then advance(Q) once. With the inference cache on, kvx [B, Q, kv_width] are x's k/v
  // projections; without them the slot's cached k/v no longer match its rows and are not used again.
  void push(int slot, const Var<T>& x, const T* kvx = nullptr) {
    GXL_CHECK(x.shape().nd == 3 && x.shape()[0] == lanes && x.shape()[2] == d, "memory: segment input ",
              x.shape().str(), " does not match [", lanes, ", Q, ", d, "]");
    const int64_t Q = x.shape()[1];
    if (mem_len == 0) return;
    window(slots[size_t(slot)].data(), x.data(), Q, d);
    if (kv_width > 0) {
      if (kvx && kv_ok[size_t(slot)])
        window(kv[size_t(slot)].data(), kvx, Q, kv_width);
      else
        kv_ok[size_t(slot)] = 0;
    }
  }
  void advance(int64_t Q) {
    for (auto& c : count) c = std::min(c + Q, mem_len);
  }

  // ---- inference cache (streaming generation: eval, no-grad, weights fixed while the memory is in use) ----
  // Per slot, the k/v projections [kv_width = 2HD] of the held rows in the same right-aligned layout, so a
  // segment projects only its own Q rows instead of all M + Q; and r_net(positions) [K, HD] for the last key
  // length K (the table depends only on K in eval). Off unless enabled; a slot whose rows were pushed
  // without k/v (e.g. by a training step) stops using its k/v until reset().
  int64_t kv_width = 0;
  std::vector<std::vector<T>> kv;  // [slot][B * mem_len * kv_width]
  std::vector<char> kv_ok;         // slot's k/v match its rows
  std::vector<std::vector<T>> rk;  // [slot][K * HD]
  std::vector<int64_t> rk_keys;    // K of rk[slot], 0 = none

  void enable_inference_cache(int64_t width) {
    GXL_CHECK(width > 0, "memory: inference cache width must be > 0, got ", width);
    kv_width = width;
    kv.assign(slots.size(), std::vector<T>(size_t(lanes * mem_len * width), T(0)));
    kv_ok.assign(slots.size(), held() == 0);
    rk.assign(slots.size(), {});
    rk_keys.assign(slots.size(), 0);
    scratch_.assign(size_t(mem_len * std::max(d, width)), T(0));
  }
  // The slot's cached k/v as a constant [B, M, kv_width] leaf (M = held()), or invalid if not usable.
  Var<T> kv_view(Tape<T>& tape, int slot) const {
    const int64_t M = held();
    if (M == 0 || kv_width == 0 || !kv_ok[size_t(slot)]) return Var<T>{};
    return rows(tape, kv[size_t(slot)], kv_width);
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
