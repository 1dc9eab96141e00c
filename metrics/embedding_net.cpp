#include "metrics/embedding_net.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "core/error.h"
#include "core/ops.h"
#include "core/safetensors.h"
#include "core/torch_checkpoint.h"

namespace gxl {

template <class T>
EmbeddingNet<T>::EmbeddingNet(int64_t pose_dim) : dim_(pose_dim) {
  const std::string e = "pose_encoder.", d = "decoder.";
  const int64_t cin[3] = {pose_dim, 128, 64}, cout[3] = {128, 64, 64}, k[3] = {3, 3, 4};
  for (int b = 0; b < 3; ++b) {
    const std::string n = e + "net." + std::to_string(b);
    enc_[b].conv = Conv1d<T>(ps_, n + ".0", cin[b], cout[b], k[b], b == 2 ? 2 : 1);
    enc_[b].bn = BatchNorm1d<T>(ps_, n + ".1", cout[b]);
  }
  enc_last_ = Conv1d<T>(ps_, e + "net.3", 64, 32, 3);
  out0_ = Linear<T>(ps_, e + "out_net.0", 320, 256, true);
  out1_ = BatchNorm1d<T>(ps_, e + "out_net.1", 256);
  out3_ = Linear<T>(ps_, e + "out_net.3", 256, 128, true);
  out4_ = BatchNorm1d<T>(ps_, e + "out_net.4", 128);
  out6_ = Linear<T>(ps_, e + "out_net.6", 128, 32, true);
  pre0_ = Linear<T>(ps_, d + "pre_net.0", 32, 64, true);
  pre1_ = BatchNorm1d<T>(ps_, d + "pre_net.1", 64);
  pre3_ = Linear<T>(ps_, d + "pre_net.3", 64, 120, true);
  dct0_ = ConvTranspose1d<T>(ps_, d + "net.0", 4, 32, 3);
  dbn1_ = BatchNorm1d<T>(ps_, d + "net.1", 32);
  dct3_ = ConvTranspose1d<T>(ps_, d + "net.3", 32, 32, 3);
  dbn4_ = BatchNorm1d<T>(ps_, d + "net.4", 32);
  dconv6_ = Conv1d<T>(ps_, d + "net.6", 32, 32, 3);
  dconv7_ = Conv1d<T>(ps_, d + "net.7", 32, pose_dim, 3);
  ps_.allocate();
  init(0);
}

template <class T>
void EmbeddingNet<T>::init(uint64_t seed) {
  Rng rng(seed);
  auto uni = [&](int idx, double fan_in) {
    if (idx < 0) return;
    const double b = 1.0 / std::sqrt(fan_in);
    T* v = ps_.value(idx);
    for (int64_t i = 0; i < ps_.entry(idx).shape.numel(); ++i) v[i] = T(rng.uniform(-b, b));
  };
  auto conv = [&](const Conv1d<T>& c) {
    uni(c.weight, double(c.fan_in()));
    uni(c.bias, double(c.fan_in()));
  };
  auto lin = [&](const Linear<T>& l) {
    uni(l.weight, double(l.in));
    uni(l.bias, double(l.in));
  };
  for (auto& b : enc_) {
    conv(b.conv);
    b.bn.reset(ps_);
  }
  conv(enc_last_);
  lin(out0_), lin(out3_), lin(out6_), lin(pre0_), lin(pre3_);
  for (auto* bn : {&out1_, &out4_, &pre1_, &dbn1_, &dbn4_}) bn->reset(ps_);
  for (auto* ct : {&dct0_, &dct3_}) {
    uni(ct->weight, double(ct->fan_in()));
    uni(ct->bias, double(ct->fan_in()));
  }
  conv(dconv6_), conv(dconv7_);
}

template <class T>
void EmbeddingNet<T>::load(const std::string& path) {
  const bool zip = [&] {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    GXL_CHECK(f, path, ": cannot open");
    char m[2] = {};
    const size_t n = std::fread(m, 1, 2, f);
    std::fclose(f);
    return n == 2 && m[0] == 'P' && m[1] == 'K';
  }();
  // name -> (shape, values) from either format; "gen_dict." prefix optional
  std::function<bool(const std::string&, std::vector<int64_t>&, std::vector<double>&)> get;
  TorchCheckpoint tc;
  SafetensorsFile sf;
  if (zip) {
    tc = TorchCheckpoint::open(path);
    if (tc.scalars().count("n_frames"))
      GXL_CHECK(tc.scalar("n_frames") == 30, path, ": n_frames ", tc.scalar("n_frames"), "; only 30 is supported");
    get = [&](const std::string& k, std::vector<int64_t>& shape, std::vector<double>& v) {
      for (const std::string& n : {"gen_dict." + k, k})
        if (tc.contains(n)) {
          shape = tc.tensor(n).shape;
          v = tc.read_f64(n);
          return true;
        }
      return false;
    };
  } else {
    sf = SafetensorsFile::open(path);
    get = [&](const std::string& k, std::vector<int64_t>& shape, std::vector<double>& v) {
      for (const std::string& n : {"gen_dict." + k, k})
        if (sf.contains(n)) {
          shape = sf.entry(n).shape;
          const std::vector<float> f = sf.read_f32(n);
          v.assign(f.begin(), f.end());
          return true;
        }
      return false;
    };
  }
  decoder_loaded_ = true;
  for (int i = 0; i < ps_.size(); ++i) {
    const auto& e = ps_.entry(i);
    std::vector<int64_t> shape;
    std::vector<double> v;
    const bool enc = e.name.rfind("pose_encoder.", 0) == 0;
    if (!get(e.name, shape, v)) {
      GXL_CHECK(!enc, path, ": the FGD encoder's tensor '", e.name, "' is missing");
      decoder_loaded_ = false;
      continue;
    }
    if (e.name.find("num_batches_tracked") != std::string::npos && shape.empty()) shape = {1};
    GXL_CHECK(int64_t(v.size()) == e.shape.numel() && shape.size() == size_t(e.shape.nd), path, ": tensor '", e.name,
              "' has ", v.size(), " values, expected shape ", e.shape.str());
    for (int d = 0; d < e.shape.nd; ++d)
      GXL_CHECK(shape[size_t(d)] == e.shape[d], path, ": tensor '", e.name, "' has the wrong shape, expected ",
                e.shape.str());
    T* dst = ps_.value(i);
    for (size_t k = 0; k < v.size(); ++k) dst[k] = T(v[k]);
  }
}

template <class T>
Var<T> EmbeddingNet<T>::encode(const Context<T>& c, const Var<T>& poses) const {
  const Shape& s = poses.shape();
  GXL_CHECK(s.nd == 3 && s[1] == kFrames && s[2] == dim_, "EmbeddingNet::encode: poses must be [N, 30, ", dim_,
            "], got ", s.str());
  Var<T> x = transpose(poses, 1, 2);  // [N, D, 30]
  for (const Block& b : enc_) x = leaky_relu(b.bn(c, b.conv(c, x)), 0.2);
  x = enc_last_(c, x);              // [N, 32, 10]
  x = reshape(x, Shape{s[0], -1});  // channel-major flatten, [N, 320]
  x = leaky_relu(out1_(c, out0_(c, x)), 1.0);
  x = leaky_relu(out4_(c, out3_(c, x)), 1.0);
  return out6_(c, x);  // [N, 32]
}

template <class T>
Var<T> EmbeddingNet<T>::decode(const Context<T>& c, const Var<T>& features) const {
  const int64_t N = features.shape()[0];
  Var<T> x = leaky_relu(pre1_(c, pre0_(c, features)), 1.0);
  x = reshape(pre3_(c, x), Shape{N, 4, 30});
  x = leaky_relu(dbn1_(c, dct0_(c, x)), 0.2);  // [N, 32, 32]
  x = leaky_relu(dbn4_(c, dct3_(c, x)), 0.2);  // [N, 32, 34]
  x = dconv7_(c, dconv6_(c, x));               // [N, D, 30]
  return transpose(x, 1, 2);
}

template class EmbeddingNet<float>;
template class EmbeddingNet<double>;

}  // namespace gxl
