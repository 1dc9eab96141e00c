// Training step (docs/model-spec.md §8): forward the batch from the lane memories, the loss of §7 over the
// active lanes, backward, global gradient-norm clip, AdamW.
// Contract:
// - compute_gradients: the lanes in b.restart start from empty memory; forward in training mode (dropout
//   from `dropout`, which advances), loss, backward. ADDS the gradient into the parameters' gradients and
//   advances `mem` by the segment; the graph stays on the tape (the caller clears it). Nothing else changes.
// - apply_gradients: clips to `clip` (0 = off) and returns the norm before clipping; when it and the loss are
//   finite, steps AdamW. Zeroes the gradients either way. A sum of gradients over workers goes between the
//   two.
// - train_step = compute_gradients + apply_gradients. When the loss or the gradient norm is not finite, the
//   optimizer is not stepped and StepResult::nonfinite says where it came from: for a non-finite loss, the
//   first op whose value is non-finite (Tape::find_nonfinite) and any non-finite parameter; for a non-finite
//   gradient norm, the step is re-run from the state before it (same batch, lane memories and dropout
//   position, kept in `before`) with the checked backward (Tape::set_check_gradients), which names the op
//   whose backward made the first non-finite gradient and the parameter it went into. Keeping `before`
//   costs one copy of the lane memories per step, into buffers reused from step to step.
#pragma once
#include <string>

#include "apps/batch.h"
#include "nn/adamw.h"
#include "nn/fk_loss.h"
#include "nn/model.h"

namespace gxl::app {

struct StepModel {
  GestureXL<float>& model;
  AdamW<float>& adam;
  const NormStats& pose_stats;  // de-standardises for the FK terms
  const FkLossWeights& loss;
  double clip = 0;
};

struct StepLoss {
  double total = 0, rot = 0, pos = 0, vel = 0, acc = 0, kin = 0;
};

struct StepResult {
  StepLoss loss;
  double grad_norm = 0;
  std::string nonfinite;  // "" when the step was applied
};

struct StepRewind {  // the state a step started from
  Memory<float> mem;
  uint64_t dropout_counter = 0;
};

StepLoss compute_gradients(Tape<float>& tape, const StepModel& m, const Batch& b, Memory<float>& mem, Rng& dropout);

double apply_gradients(const StepModel& m, double loss);

StepResult train_step(Tape<float>& tape, const StepModel& m, const Batch& b, Memory<float>& mem, Rng& dropout,
                      StepRewind& before);

}  // namespace gxl::app
