// PyTorch checkpoints (torch.save, zip format since PyTorch 1.6), read natively.
//
// Layout: a zip archive with "<archive>/data.pkl" (a pickle, protocol 2 as torch.save writes it) and one
// raw little-endian storage per tensor in "<archive>/data/<key>". The pickle names each storage by a
// persistent id ('storage', torch.<Type>Storage, key, location, numel) and rebuilds tensors with
// torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...).
//
// Contract:
// - open() reads the archive and the pickle eagerly. What a state_dict or a dict of them holds is kept:
//   tensors (any of F32 F64 F16 BF16 I64 I32 I16 I8 U8 BOOL storages, any strides and storage offsets, so
//   views sharing a storage work) and int / float / bool scalars. Nested dicts flatten to dotted names
//   ("gen_dict.pose_encoder.net.0.0.weight"); lists and tuples of tensors use the index as the name part.
//   Strings, None and other leaves are skipped.
// - Errors are gxl::Error naming the file and, where there is one, the key: not a zip archive, no data.pkl,
//   an unsupported pickle opcode or global (with its byte offset), a missing storage, a storage whose bytes
//   do not match its numel, a tensor that reaches outside its storage.
// - read_f32 / read_f64 return a tensor's elements in row-major order of its shape (strides applied),
//   converted from any stored dtype.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace gxl {

struct TorchTensorInfo {
  std::string dtype;  // safetensors-style name: "F32", "F64", "F16", "BF16", "I64", "I32", "I16", "I8", "U8", "BOOL"
  std::vector<int64_t> shape, stride;
  int64_t offset = 0;   // in elements, within the storage
  std::string storage;  // storage key (file data/<key>)
  int64_t numel() const;
};

class TorchCheckpoint {
 public:
  static TorchCheckpoint open(const std::string& path);

  const std::string& path() const { return path_; }
  // Tensor names in pickle order.
  const std::vector<std::string>& names() const { return names_; }
  bool contains(const std::string& name) const { return tensors_.count(name) != 0; }
  const TorchTensorInfo& tensor(const std::string& name) const;  // throws naming the file and key
  // int, float and bool leaves (bool as 0/1).
  const std::map<std::string, double>& scalars() const { return scalars_; }
  double scalar(const std::string& name) const;  // throws naming the file and key

  std::vector<float> read_f32(const std::string& name) const;
  std::vector<double> read_f64(const std::string& name) const;

 private:
  std::string path_;
  std::vector<std::string> names_;
  std::map<std::string, TorchTensorInfo> tensors_;
  std::map<std::string, double> scalars_;
  std::map<std::string, std::vector<uint8_t>> storages_;  // key -> raw bytes
  std::map<std::string, std::string> storage_dtype_;
};

// Bytes per element of a TorchTensorInfo dtype, 0 if unknown.
int torch_dtype_size(const std::string& dtype);

}  // namespace gxl
