// The training loop of docs/model-spec.md §8 with the loss of §7.
//
// Lanes: the batch holds `lanes` parallel lanes; each walks through whole files seg_len frames at a time,
// carrying its memory across steps (detached). A lane that finishes a file starts its next file with empty
// memory, so no segment or memory ever mixes two files. Frames after a file's last full segment (fewer than
// seg_len) are not trained on. Files are dealt to lanes per epoch from a seeded shuffle, longest-queue-last,
// and a lane with no file left idles (fed zeros, excluded from the loss) until the epoch ends.
//
// Inputs: audio features are standardised per dimension with the mean and population std of both streams over
// all training frames (saved as gesturexl.audio_norm; generation applies the same); text vectors are used as is.
//
// Determinism: the file order depends only on (seed, epoch), dropout masks on one counter-based stream, and
// all kernels are deterministic for a fixed thread count, so the same seed and data give a bit-identical run
// on the same machine. A checkpoint holds weights, AdamW state, the dropout stream position and the lane
// memories (sidecar), so --resume continues bit-identically.
//
// Stops: a step whose loss or gradient norm is not finite is not applied; train throws a gxl::Error naming the
// step, the epoch, the last good checkpoint and the culprit found by apps/train_step.h (the first non-finite
// value for the loss; for the gradient, the op and parameter named by a checked re-run of the same step).
//
// Parts: apps/training_data.h (loading, standardisation), lane_plan.h and batch.h (lanes), train_step.h,
// train_state.h and train_checkpoint.h (save and resume), validation.h.
//
// Outputs in RUN/: last.safetensors, best.safetensors (lowest validation loss), epoch_NNNN.safetensors every
// save_every epochs, metrics.jsonl (one JSON object per step and per validation), loss.png at the end.
#pragma once
#include <cstdint>
#include <functional>
#include <string>

#include "nn/config.h"
#include "nn/fk_loss.h"

namespace gxl::app {

struct TrainOptions {
  std::string data;     // feature cache (has manifest.json) or GENEA-layout dataset (prepared into RUN/cache)
  std::string vectors;  // word vectors, when data is a dataset
  std::string config;   // ModelConfig JSON; audio/text/pose dims and n_speakers are taken from the data
  std::string out = "runs/gesturexl";
  std::string init;               // checkpoint to start from (weights only)
  bool resume = false;            // continue RUN/last.safetensors
  int64_t epochs = 0, steps = 0;  // stop after whichever is given (steps counts optimizer steps in total)
  int64_t lanes = 32;
  double lr = 1e-5;
  double clip = 0;         // global gradient-norm clip, 0 = off
  int64_t save_every = 0;  // epochs between epoch_NNNN checkpoints, 0 = never
  int64_t save_steps = 0;  // also refresh last.safetensors every N steps (mid-epoch resume), 0 = epoch ends only
  uint64_t seed = 1;
  FkLossWeights loss;
  int threads = 0;  // 0 = OpenMP default
  bool quiet = false;
};

struct StepInfo {
  int64_t epoch, step, step_in_epoch, steps_in_epoch, total_steps;  // total_steps 0 if unknown
  double total, rot, pos, vel, acc, kin, grad_norm, frames_per_s, elapsed_s;
};

struct ValInfo {
  int64_t epoch, step;
  double train_loss, val_loss;  // val_loss NaN if there is no validation split
  bool best;
};

struct TrainResult {
  int64_t steps = 0, epochs = 0;
  double first_loss = 0, last_loss = 0;  // mean training loss of the first / last epoch run
  double best_val = 0;
  std::string run_dir, last_ckpt, best_ckpt, metrics, plot;
};

struct TrainCallbacks {
  std::function<void(const std::string&)> log;  // one line, no newline
  std::function<void(const StepInfo&)> step;
  std::function<void(const ValInfo&)> validation;
};

TrainResult train(const TrainOptions& opt, const TrainCallbacks& cb);

}  // namespace gxl::app
