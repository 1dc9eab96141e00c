// safetensors files: the checkpoint format (huggingface/safetensors layout).
//
// Layout: 8-byte little-endian u64 header length N, N bytes of UTF-8 JSON
//   {"name": {"dtype": "F32", "shape": [..], "data_offsets": [begin, end]}, ..., "__metadata__": {str: str}}
// then the raw little-endian tensor bytes; offsets are relative to the end of the header.
//
// Contract:
// - SafetensorsFile::open reads and validates the whole header without touching tensor data: header length
//   beyond the file, invalid or duplicate-key JSON, a missing or ill-typed dtype/shape/data_offsets, offsets
//   out of range, overlapping or leaving holes (as the reference implementation demands, the tensors tile the
//   data section exactly), shape product * dtype size != byte span, and a file shorter (or longer) than the
//   header says are all gxl::Error naming the file and the key. Every accepted dtype has a known size; only
//   F32, F64, F16 and BF16 can be read as float (read_f32 of any other dtype names the key and dtype).
// - write_safetensors writes F32 tensors with keys sorted, data in key order, the header padded with
//   spaces to a multiple of 8 bytes, atomically (core/atomic_file.h: a unique temporary, fsync, rename). A
//   failure leaves no temporary and never a half-written PATH. Names and metadata must be valid UTF-8.
// - A header nested deeper than 64 levels is refused before it is parsed.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace gxl {

struct SafetensorsEntry {
  std::string dtype;            // "F32", "F64", "F16", "BF16", "I64", ...
  std::vector<int64_t> shape;   // [] is a scalar (one element)
  uint64_t begin = 0, end = 0;  // byte range within the data section
  int64_t numel() const;
};

class SafetensorsFile {
 public:
  static SafetensorsFile open(const std::string& path);

  const std::string& path() const { return path_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::map<std::string, SafetensorsEntry>& entries() const { return entries_; }
  bool contains(const std::string& name) const { return entries_.count(name) != 0; }
  const SafetensorsEntry& entry(const std::string& name) const;  // throws naming the file and key

  // The tensor's elements converted to float, into dst[0, numel).
  void read_f32(const std::string& name, float* dst) const;
  std::vector<float> read_f32(const std::string& name) const;

 private:
  std::string path_;
  uint64_t data_start_ = 0;  // 8 + N
  std::map<std::string, std::string> metadata_;
  std::map<std::string, SafetensorsEntry> entries_;
};

// One F32 tensor to write; data holds shape's product elements and must outlive the call.
struct SafetensorsTensorRef {
  std::string name;
  std::vector<int64_t> shape;
  const float* data = nullptr;
};

void write_safetensors(const std::string& path, const std::vector<SafetensorsTensorRef>& tensors,
                       const std::map<std::string, std::string>& metadata = {});

// Bytes per element of a safetensors dtype name, or 0 if unknown.
int safetensors_dtype_size(const std::string& dtype);

}  // namespace gxl
