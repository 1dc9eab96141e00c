// Validation loss: every validation session run segment by segment from empty memory in eval mode under
// no-grad, as inference runs it (docs/model-spec.md §8), and scored with the training loss (§7).
// Contract: the mean over all full segments (seg_len frames) of all sessions of the per-segment total loss;
// frames after a session's last full segment are not scored. NaN when there is no such segment.
// The loop is GestureXL::forward with a plain memory, not nn/inference.h: run_inference_streaming reuses the
// k/v projections of memory rows computed when they were the current segment (a GEMM over Q rows) instead of
// projecting [memory ; segment] (M + Q rows) again, which rounds differently, so its losses differ from this
// loop's in the last digits (checked: 15.046132 against 15.046133 on the tiny dataset) and checkpoints and
// metrics would no longer match earlier runs.
#pragma once
#include <vector>

#include "apps/training_data.h"
#include "nn/fk_loss.h"
#include "nn/model.h"

namespace gxl::app {

double validation_loss(const GestureXL<float>& model, const TrainingData& data, const FkLossWeights& w);

}  // namespace gxl::app
