// Arena: a bump allocator for one training step's activations, gradients and saved state.
// reset() keeps the memory, so a step with the same shapes as the last one allocates nothing.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace gxl {

class Arena {
 public:
  explicit Arena(size_t first_chunk_bytes = size_t(1) << 20) : first_chunk_(first_chunk_bytes) {}
  ~Arena();
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  // 64-byte aligned, uninitialised.
  void* alloc(size_t bytes);
  // Forgets every allocation and keeps every chunk (already paged in), so the next identical step makes
  // the same allocations in the same chunks without touching the system allocator or the page tables.
  void reset();

  size_t used() const;
  size_t capacity() const;
  size_t system_allocations() const { return system_allocs_; }

 private:
  struct Chunk {
    std::byte* data;
    size_t size, used;
  };
  void add_chunk(size_t min_bytes);
  std::vector<Chunk> chunks_;
  size_t current_ = 0;
  size_t first_chunk_;
  size_t system_allocs_ = 0;
};

}  // namespace gxl
