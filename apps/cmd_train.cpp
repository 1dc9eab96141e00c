// gesturexl train: the training loop of apps/trainer.h behind flags.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/progress.h"
#include "apps/trainer.h"
#include "nn/checkpoint.h"

namespace gxl::app {

int cmd_train(int argc, char** argv) {
  Args a("train",
         {{"--data", true, "feature cache (gesturexl prepare) or GENEA-layout dataset folder"},
          {"--vectors", true, "word vectors, when --data is a dataset folder"},
          {"--config", true, "model config JSON (default: configs/paper.json sizes); data dims come from the data"},
          {"--out", true, "run directory (default runs/gesturexl)"},
          {"--epochs", true, "epochs to train"},
          {"--steps", true, "optimizer steps to train (whichever of --epochs/--steps comes first)"},
          {"--resume", false, "continue RUN/last.safetensors bit-identically"},
          {"--init", true, "start from the weights of a checkpoint"},
          {"--lanes", true, "parallel lanes per batch (default 32)"},
          {"--lr", true, "AdamW learning rate (default 1e-5)"},
          {"--clip", true, "global gradient-norm clip (default off)"},
          {"--save-every", true, "also keep RUN/epoch_NNNN.safetensors every N epochs"},
          {"--save-steps", true, "refresh RUN/last.safetensors every N steps (mid-epoch resume)"},
          {"--seed", true, "seed for init, file order and dropout (default 1)"},
          {"--threads", true, "compute threads (default: OpenMP default)"},
          {"--w-rot", true, "loss weight lambda_r (1)"},
          {"--w-pos", true, "loss weight lambda_p (0.01)"},
          {"--w-vel", true, "loss weight lambda_v (0.5)"},
          {"--w-acc", true, "loss weight lambda_a (0.5)"},
          {"--w-kin", true, "loss weight lambda_v2 (0.2)"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf(
        "%s",
        a.usage(
             "--data DIR|CACHE [--config FILE] [--out RUN] [--epochs N | --steps N] [--resume] [--init CKPT]",
             "  gesturexl prepare --data mydata --out cache --vectors cc.en.300.bin\n"
             "  gesturexl train --data cache --config configs/paper.json --out runs/paper --epochs 100\n"
             "  gesturexl train --data cache --config configs/paper.json --out runs/paper --epochs 200 --resume\n"
             "  gesturexl train --data testdata/genea_tiny --vectors testdata/wordvec/gensim/lee_fasttext_new.bin \\\n"
             "      --config configs/small.json --lanes 3 --steps 50 --lr 1e-4")
            .c_str());
    return a.help() ? 0 : 2;
  }
  TrainOptions o;
  o.data = a.str("--data");
  o.vectors = a.str("--vectors", "");
  o.config = a.str("--config", "");
  o.out = a.str("--out", o.out);
  o.epochs = a.integer("--epochs", 0);
  o.steps = a.integer("--steps", 0);
  o.resume = a.has("--resume");
  o.init = a.str("--init", "");
  o.lanes = a.integer("--lanes", 32);
  o.lr = a.real("--lr", 1e-5);
  o.clip = a.real("--clip", 0);
  o.save_every = a.integer("--save-every", 0);
  o.save_steps = a.integer("--save-steps", 0);
  o.seed = uint64_t(a.integer("--seed", 1));
  o.threads = int(a.integer("--threads", 0));
  o.loss.rot = a.real("--w-rot", o.loss.rot);
  o.loss.pos = a.real("--w-pos", o.loss.pos);
  o.loss.vel = a.real("--w-vel", o.loss.vel);
  o.loss.acc = a.real("--w-acc", o.loss.acc);
  o.loss.kin = a.real("--w-kin", o.loss.kin);
  // Validate what can be checked before anything is written.
  GXL_CHECK(std::filesystem::exists(o.data), "train: --data '", o.data, "' does not exist");
  GXL_CHECK(o.config.empty() || std::filesystem::exists(o.config), "train: --config '", o.config, "' does not exist");
  GXL_CHECK(o.init.empty() || std::filesystem::exists(o.init), "train: --init '", o.init, "' does not exist");
  GXL_CHECK(o.epochs >= 0 && o.steps >= 0 && (o.epochs > 0 || o.steps > 0),
            "train: give --epochs N or --steps N (positive)");
  GXL_CHECK(o.lr > 0 && std::isfinite(o.lr), "train: --lr must be a positive number");
  if (o.resume) {
    // A model-only checkpoint (from --init or an export) has no training state to continue from.
    const std::string last = (std::filesystem::path(o.out) / "last.safetensors").string();
    if (std::filesystem::exists(last))
      GXL_CHECK(read_checkpoint_info(last).metadata.count("gesturexl.train_state"), "train --resume: '", last,
                "' has no training state (metadata 'gesturexl.train_state'): it holds a model only; start a new run "
                "with --init ",
                last);
  }

  std::unique_ptr<Progress> bar;
  int64_t bar_epoch = -1;
  TrainCallbacks cb;
  cb.log = [&](const std::string& s) {
    if (bar)
      bar->note(s);
    else
      std::printf("%s\n", s.c_str());
  };
  cb.step = [&](const StepInfo& s) {
    if (!bar || s.epoch != bar_epoch) {
      bar = std::make_unique<Progress>(s.steps_in_epoch, "epoch " + std::to_string(s.epoch));
      bar_epoch = s.epoch;
    }
    char extra[256];
    std::snprintf(extra, sizeof extra,
                  "step %lld loss %.4f (rot %.4f pos %.3f vel %.3f acc %.3f kin %.3f) %.0f frames/s", (long long)s.step,
                  s.total, s.rot, s.pos, s.vel, s.acc, s.kin, s.frames_per_s);
    bar->update(s.step_in_epoch, extra);
  };
  cb.validation = [&](const ValInfo& v) {
    if (bar) bar->finish();
    bar.reset();
    std::printf("epoch %lld: train loss %.5f, val loss %s%s\n", (long long)v.epoch, v.train_loss,
                std::isfinite(v.val_loss) ? std::to_string(v.val_loss).c_str() : "n/a (no val split)",
                v.best ? " (best)" : "");
    std::fflush(stdout);
  };
  TrainResult r = train(o, cb);
  if (bar) bar->finish();
  std::printf(
      "trained %lld steps, %lld epochs\n  last checkpoint: %s\n  best checkpoint: %s\n  metrics: %s\n  loss plot: %s\n",
      (long long)r.steps, (long long)r.epochs, r.last_ckpt.c_str(),
      std::filesystem::exists(r.best_ckpt) ? r.best_ckpt.c_str() : "(none: no validation split)", r.metrics.c_str(),
      r.plot.empty() ? "(none)" : r.plot.c_str());
  return 0;
}

}  // namespace gxl::app
