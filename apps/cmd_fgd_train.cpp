// gesturexl fgd-train: trains the GENEA 2023 FGD autoencoder (metrics/embedding_net.h) on any BVH set with the
// challenge's settings (its train_AE.py): 30-frame windows at stride 15 of the 56 joints' PyMO positions,
// z-scored with the data's own per-channel mean and std (numpy's population std over every frame, as its
// calculate_mean_std.py; a constant channel gets std 1), L1 on poses plus L1 on frame differences (per-window
// means, summed over the batch), Adam lr 5e-4 betas (0.5, 0.999), batch 64 shuffled with the last partial batch
// dropped (a set smaller than one batch trains on all its windows as one batch), 50 epochs. Writes the weights
// (PyTorch names) and "norm.mean" / "norm.std" as safetensors, which evaluate --fgd-checkpoint takes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/progress.h"
#include "core/error.h"
#include "core/ops.h"
#include "core/safetensors.h"
#include "data/bvh.h"
#include "metrics/evaluation.h"
#include "metrics/fgd.h"
#include "nn/adamw.h"

namespace gxl::app {

int cmd_fgd_train(int argc, char** argv) {
  Args a("fgd-train",
         {{"--data", true, "BVH set on the GENEA 2023 skeleton: a folder of .bvh files or one file"},
          {"--out", true, "output extractor (.safetensors)"},
          {"--epochs", true, "epochs (default 50)"},
          {"--batch", true, "windows per batch (default 64)"},
          {"--lr", true, "Adam learning rate (default 5e-4)"},
          {"--seed", true, "initialisation and shuffling seed (default 1)"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s",
                a.usage("--data DIR --out extractor.safetensors",
                        "  gesturexl fgd-train --data data/trn/bvh --out fgd_extractor.safetensors\n"
                        "  gesturexl evaluate --natural a --generated b --fgd-checkpoint fgd_extractor.safetensors\n")
                    .c_str());
    return a.help() ? 0 : 2;
  }
  const std::vector<std::string> files = list_bvh(a.str("--data"));
  const std::string out = a.str("--out");
  for (const auto& f : files) check_not_same_file(out, f);
  const int epochs = int(a.integer("--epochs", 50));
  const int64_t batch_req = a.integer("--batch", 64);
  const uint64_t seed = uint64_t(a.integer("--seed", 1));
  GXL_CHECK(epochs >= 1 && batch_req >= 2, "fgd-train: --epochs must be >= 1 and --batch >= 2");

  // Positions, then the data's normalisation.
  std::vector<JointPositions> pos;
  for (const auto& f : files) pos.push_back(pymo_joint_positions(read_bvh(f), f));
  FgdNorm norm{std::vector<double>(kFgdDim, 0.0), std::vector<double>(kFgdDim, 0.0)};
  int64_t frames = 0;
  for (const auto& x : pos) {
    frames += x.frames;
    for (int t = 0; t < x.frames; ++t)
      for (int64_t c = 0; c < kFgdDim; ++c) norm.mean[size_t(c)] += x.p[size_t(t * kFgdDim + c)];
  }
  GXL_CHECK(frames > 0, "fgd-train: no frames in ", a.str("--data"));
  for (auto& m : norm.mean) m /= double(frames);
  for (const auto& x : pos)
    for (int t = 0; t < x.frames; ++t)
      for (int64_t c = 0; c < kFgdDim; ++c) {
        const double d = x.p[size_t(t * kFgdDim + c)] - norm.mean[size_t(c)];
        norm.std[size_t(c)] += d * d;
      }
  for (auto& s : norm.std) s = std::sqrt(s / double(frames)) > 1e-8 ? std::sqrt(s / double(frames)) : 1.0;
  std::vector<float> windows;
  int64_t n = 0;
  for (const auto& x : pos) n += fgd_windows(x, norm, windows);
  GXL_CHECK(n >= 2, "fgd-train: ", n, " windows of 30 frames in ", a.str("--data"), "; need at least 2");
  const int64_t batch = std::min(batch_req, n), per = kFgdWindow * kFgdDim, steps = n / batch;
  std::printf("fgd-train: %zu files, %lld frames, %lld windows, %lld batches of %lld per epoch\n", files.size(),
              (long long)frames, (long long)n, (long long)steps, (long long)batch);

  EmbeddingNet<float> net(kFgdDim);
  net.init(seed);
  AdamWOptions ao;
  ao.lr = a.real("--lr", 5e-4);
  ao.beta1 = 0.5;
  ao.beta2 = 0.999;
  ao.weight_decay = 0;  // torch.optim.Adam without weight decay
  AdamW<float> opt(net.params(), ao);
  Tape<float> tape;
  Rng shuffle(seed * 7919 + 1), drop(0);
  std::vector<int64_t> order(static_cast<size_t>(n));
  std::vector<float> xb(static_cast<size_t>(batch * per));
  Progress bar(epochs, "fgd-train");
  double first = 0, last = 0;
  for (int ep = 0; ep < epochs; ++ep) {
    std::iota(order.begin(), order.end(), 0);
    for (int64_t i = n - 1; i > 0; --i)
      std::swap(order[size_t(i)], order[size_t(shuffle.next_u64() % uint64_t(i + 1))]);
    double total = 0;
    for (int64_t s = 0; s < steps; ++s) {
      for (int64_t b = 0; b < batch; ++b)
        std::copy_n(windows.data() + order[size_t(s * batch + b)] * per, per, xb.data() + b * per);
      tape.clear();
      net.params().zero_grad();
      Context<float> ctx{tape, net.params(), drop, true};
      Var<float> x = tape.input({batch, kFgdWindow, kFgdDim}, xb.data(), false);
      Var<float> y = net.decode(ctx, net.encode(ctx, x));
      // per-window mean L1 of poses and of frame differences, summed over the batch
      Var<float> l = mean(abs(sub(y, x)), {1, 2});
      Var<float> dy = sub(narrow(y, 1, 1, kFgdWindow - 1), narrow(y, 1, 0, kFgdWindow - 1));
      Var<float> dx = sub(narrow(x, 1, 1, kFgdWindow - 1), narrow(x, 1, 0, kFgdWindow - 1));
      Var<float> loss = sum(add(l, mean(abs(sub(dy, dx)), {1, 2})));
      tape.backward(loss);
      opt.step();
      total += double(loss.item());
    }
    last = total / double(steps);
    if (ep == 0) first = last;
    char extra[64];
    std::snprintf(extra, sizeof extra, "loss %.4f", last);
    bar.update(ep + 1, extra);
  }
  bar.finish();
  std::printf("fgd-train: loss per batch %.4f (epoch 1) -> %.4f (epoch %d)\n", first, last, epochs);

  std::vector<SafetensorsTensorRef> refs;
  ParamStore<float>& ps = net.params();
  for (int i = 0; i < ps.size(); ++i) {
    std::vector<int64_t> shape(ps.entry(i).shape.d, ps.entry(i).shape.d + ps.entry(i).shape.nd);
    refs.push_back({ps.entry(i).name, shape, ps.value(i)});
  }
  std::vector<float> mu(norm.mean.begin(), norm.mean.end()), sd(norm.std.begin(), norm.std.end());
  refs.push_back({"norm.mean", {kFgdDim}, mu.data()});
  refs.push_back({"norm.std", {kFgdDim}, sd.data()});
  write_safetensors(
      out, refs,
      {{"gesturexl.fgd_extractor", "{\"pose_dim\": 168, \"n_frames\": 30, \"epochs\": " + std::to_string(epochs) +
                                       ", \"windows\": " + std::to_string(n) + "}"}});
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

}  // namespace gxl::app
