#include "core/arena.h"

#include <sys/mman.h>

#include <cstdlib>
#include <new>

namespace gxl {

namespace {
constexpr size_t kAlign = 64;
size_t round_up(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }
}  // namespace

Arena::~Arena() {
  for (auto& c : chunks_) std::free(c.data);
}

void Arena::add_chunk(size_t min_bytes) {
  size_t size = round_up(std::max(min_bytes, chunks_.empty() ? first_chunk_ : chunks_.back().size * 2));
  // Chunks of 2 MiB and more sit on transparent huge pages (THP "madvise" mode, Debian's default): a fresh
  // chunk then takes one page fault per 2 MiB instead of per 4 KiB, and the GEMMs walking it miss the TLB less.
  constexpr size_t kHuge = size_t(2) << 20;
  const bool huge = size >= kHuge;
  if (huge) size = (size + kHuge - 1) / kHuge * kHuge;
  auto* p = static_cast<std::byte*>(std::aligned_alloc(huge ? kHuge : kAlign, size));
  if (!p) throw std::bad_alloc();
  if (huge) madvise(p, size, MADV_HUGEPAGE);  // advice only: without THP the chunk is ordinary memory
  ++system_allocs_;
  chunks_.push_back({p, size, 0});
}

void* Arena::alloc(size_t bytes) {
  bytes = round_up(bytes ? bytes : kAlign);
  while (current_ < chunks_.size() && chunks_[current_].used + bytes > chunks_[current_].size) ++current_;
  if (current_ == chunks_.size()) add_chunk(bytes);
  Chunk& c = chunks_[current_];
  void* p = c.data + c.used;
  c.used += bytes;
  return p;
}

// The chunks are kept as they are, not merged into a new block: a merged block is fresh memory, and the next
// step would pay a page fault per 4 KiB of it (a 2 GB arena at the paper config, b4: that step ran at half
// speed). Kept chunks are already mapped, and an identical step walks them in the same order.
void Arena::reset() {
  for (auto& c : chunks_) c.used = 0;
  current_ = 0;
}

size_t Arena::used() const {
  size_t u = 0;
  for (auto& c : chunks_) u += c.used;
  return u;
}

size_t Arena::capacity() const {
  size_t u = 0;
  for (auto& c : chunks_) u += c.size;
  return u;
}

}  // namespace gxl
