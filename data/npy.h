// NumPy .npy arrays of float32, the on-disk format of every cached feature and target.
// Contract: read_npy accepts format versions 1.0, 2.0 and 3.0, dtype '<f4' (or '<f8', converted to
// float) in C order; anything else (fortran_order, other dtypes, truncated data, bad magic) throws
// gxl::Error naming the file and the header field; a shape is checked against the file size before any
// allocation. write_npy writes v1.0 '<f4' C order atomically (core/atomic_file.h), so a reader never sees a
// half-written file.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace gxl {

struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<float> data;
};

NpyArray read_npy(const std::string& path);
void write_npy(const std::string& path, const std::vector<int64_t>& shape, const float* data);

}  // namespace gxl
