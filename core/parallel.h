// Threading policy for our own kernels: OpenMP over independent rows or elements, and only when the work
// is large enough to beat the fork/join cost. GEMM threads itself (core/gemm.h) and is never called from
// inside these loops with more than one thread.
#pragma once
#include <cstdint>

namespace gxl {
constexpr int64_t kParallelMinWork = 1 << 15;  // elements (or row*width) below which we stay serial
}  // namespace gxl

#define GXL_PRAGMA(x) _Pragma(#x)
#define GXL_PARALLEL_FOR(work) GXL_PRAGMA(omp parallel for schedule(static) if ((work) >= ::gxl::kParallelMinWork))
