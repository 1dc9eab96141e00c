// The GENEA 2023 FGD autoencoder (the challenge's evaluation_metric/embedding_net.py: EmbeddingNet(168, 30)) on
// our engine, with the challenge's parameter names, so the official checkpoint loads by name.
//
// Encoder (PoseEncoderConv), poses [N, 30, D] -> features [N, 32] (docs/metrics.md §1.4):
//   transpose to [N, D, 30]; net.0..2: Conv1d + BatchNorm1d + LeakyReLU(0.2) (k3 s1, k3 s1, k4 s2), net.3:
//   Conv1d(64, 32, 3); flatten [N, 320]; out_net: Linear(320, 256) BN LeakyReLU(1) Linear(256, 128) BN
//   LeakyReLU(1) Linear(128, 32) (slope 1: the original's nn.LeakyReLU(True)).
// Decoder (PoseDecoderConv), [N, 32] -> [N, 30, D]: pre_net Linear(32, 64) BN LeakyReLU(1) Linear(64, 120);
//   view [N, 4, 30]; net: ConvTranspose1d(4, 32, 3) BN LeakyReLU(0.2) ConvTranspose1d(32, 32, 3) BN
//   LeakyReLU(0.2) Conv1d(32, 32, 3) Conv1d(32, D, 3); transpose to [N, 30, D].
// Parameter names: "pose_encoder.net.0.0.weight", ..., "decoder.net.7.bias" (PyTorch's state_dict keys,
// BatchNorm buffers included).
// Contract: load() takes a torch.save checkpoint ({pose_dim, n_frames, gen_dict} as the challenge saves it, or a
// bare state_dict), or a safetensors file (fgd-train's, or import-torch's with or without the "gen_dict." prefix).
// The encoder's tensors are required; the decoder's are loaded when present (decoder_loaded()). A missing key or
// a shape mismatch is an error naming the file and the key. Only n_frames = 30 is supported.
#pragma once
#include <cstdint>
#include <string>

#include "core/param_store.h"
#include "nn/batch_norm1d.h"
#include "nn/context.h"
#include "nn/conv1d.h"
#include "nn/conv_transpose1d.h"
#include "nn/leaky_relu.h"
#include "nn/linear.h"

namespace gxl {

template <class T>
class EmbeddingNet {
 public:
  static constexpr int64_t kFrames = 30, kFeatures = 32;
  explicit EmbeddingNet(int64_t pose_dim = 168);

  ParamStore<T>& params() { return ps_; }
  int64_t pose_dim() const { return dim_; }
  // PyTorch's default initialisation (U(+-1/sqrt(fan_in)) for weights and biases, BatchNorm 1 / 0 / 0 / 1).
  void init(uint64_t seed);
  void load(const std::string& path);
  bool decoder_loaded() const { return decoder_loaded_; }

  Var<T> encode(const Context<T>& c, const Var<T>& poses) const;
  Var<T> decode(const Context<T>& c, const Var<T>& features) const;

 private:
  struct Block {  // Conv1d + BatchNorm1d + LeakyReLU(0.2)
    Conv1d<T> conv;
    BatchNorm1d<T> bn;
  };
  int64_t dim_;
  ParamStore<T> ps_;
  Block enc_[3];
  Conv1d<T> enc_last_;
  Linear<T> out0_, out3_, out6_;
  BatchNorm1d<T> out1_, out4_;
  Linear<T> pre0_, pre3_;
  BatchNorm1d<T> pre1_;
  ConvTranspose1d<T> dct0_, dct3_;
  BatchNorm1d<T> dbn1_, dbn4_;
  Conv1d<T> dconv6_, dconv7_;
  bool decoder_loaded_ = false;
};

}  // namespace gxl
