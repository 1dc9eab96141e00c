// Training checkpoint: a model checkpoint (nn/checkpoint.h) with everything generation and --resume need.
// Contract:
// - save_train_checkpoint writes the weights and the metadata gesturexl.norm_stats, .audio_norm, .speakers,
//   .skeletons, .features, .train_state (apps/train_state.h) and .bvh_template (when the data has one).
//   With `resume` (AdamW state and lane memories), the checkpoint is resumable: it also holds the optimizer
//   state, and mid-epoch (step_in_epoch > 0) the lane memories go to the sidecar RUN/memory-stepN.safetensors
//   named in the state; sidecars no checkpoint points to any more are removed. Without it, weights only.
// - resume_train_checkpoint loads weights, optimizer state and lane memories of a resumable checkpoint and
//   returns its state; the checkpoint must have been made with the same lanes and seed (else a gxl::Error
//   saying which to pass).
#pragma once
#include <string>

#include "apps/train_state.h"
#include "apps/training_data.h"
#include "nn/adamw.h"
#include "nn/config.h"
#include "nn/memory.h"

namespace gxl::app {

struct ResumeParts {  // what a resumable checkpoint adds to the weights
  AdamW<float>* adam;
  Memory<float>* mem;
};

void save_train_checkpoint(const std::string& path, const std::string& run_dir, const ModelConfig& cfg,
                           const ParamStore<float>& params, const TrainingData& data, TrainState state,
                           const ResumeParts* resume);

TrainState resume_train_checkpoint(const std::string& path, const std::string& run_dir, const ModelConfig& cfg,
                                   ParamStore<float>& params, const ResumeParts& into, uint64_t seed);

}  // namespace gxl::app
