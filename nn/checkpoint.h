// Model checkpoints as safetensors files.
//
// Contract:
// - Tensors: every ParamStore entry as F32 under its own name (the docs/model-spec.md §5 keys), so a
//   state_dict saved from the PyTorch reference (or by hand with numpy) with those names loads as is.
// - __metadata__: "gesturexl.config" = ModelConfig::to_json().dump(); any extra string entries the caller
//   passes (e.g. "gesturexl.norm_stats", "gesturexl.skeletons", "gesturexl.speakers",
//   "gesturexl.train_state"); foreign entries (torch's "format": "pt") are kept on load.
// - Optional AdamW state: tensors "optimizer.exp_avg.<name>" and "optimizer.exp_avg_sq.<name>" for every
//   parameter, and metadata "gesturexl.optimizer" = {"lr","beta1","beta2","eps","weight_decay",
//   "steps": {name: t}}. The hyper-parameters are recorded for information; load restores only m, v and
//   the steps (the caller owns the options).
// - load_checkpoint validates everything before it writes a single value: the config must equal
//   `expected` (differing keys are named), every store entry must be present as F32 with its shape, and
//   no tensor outside the optimizer.* namespace may be unknown; with `opt`, the optimizer state must be
//   complete and match. Any failure is a gxl::Error naming the file and the key; a validation failure
//   leaves the store and optimizer as they were (only an I/O error while reading the already validated
//   data, e.g. the file being truncated underneath us, can leave the store partly loaded; the optimizer
//   is staged and set all at once). Without `opt`, optimizer.* tensors are ignored.
// - save_checkpoint writes atomically (core/atomic_file.h): a reader never sees half a checkpoint.
// - read_checkpoint_info checks the shapes that pin every size of the stored config (embeddings, decoder,
//   each layer's o_net and feed-forward) before anyone builds a model of that size.
// - A non-finite weight or optimizer value is an error naming the file and tensor.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "core/param_store.h"
#include "nn/adamw.h"
#include "nn/config.h"

namespace gxl {

inline constexpr const char* kCheckpointConfigKey = "gesturexl.config";
inline constexpr const char* kCheckpointOptimizerKey = "gesturexl.optimizer";

struct CheckpointInfo {
  ModelConfig config;
  std::map<std::string, std::string> metadata;  // every __metadata__ entry, the config's included
  std::vector<std::string> tensors;             // model tensor names (optimizer.* excluded), sorted
  bool has_optimizer = false;
};

void save_checkpoint(const std::string& path, const ModelConfig& config, const ParamStore<float>& store,
                     const std::map<std::string, std::string>& extra_metadata = {}, const AdamW<float>* opt = nullptr);

// Config and metadata only; no tensor data is read.
CheckpointInfo read_checkpoint_info(const std::string& path);

void load_checkpoint(const std::string& path, const ModelConfig& expected, ParamStore<float>& into,
                     AdamW<float>* opt = nullptr, std::map<std::string, std::string>* metadata_out = nullptr);

}  // namespace gxl
