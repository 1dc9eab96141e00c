// Helpers of the apps tests: a scratch folder, running the built gesturexl binary, and a tiny trained-format
// checkpoint (random weights, real GENEA skeleton, norm stats and template) made the way the trainer saves one.
#pragma once
#include <string>
#include <vector>

struct TempDir {
  std::string path;
  explicit TempDir(const std::string& name);  // fresh, empty
  ~TempDir();
};

struct CliResult {
  int status = -1;     // exit code
  std::string output;  // stdout and stderr together
};

// Runs GXL_BINARY with the arguments (each shell-quoted).
CliResult run_cli(const std::vector<std::string>& args);

// Writes DIR/tiny.safetensors: GestureXL<float> (d_model 16, 1 self + 1 cross layer, seg 30, mem 60),
// audio_dim = audio_feature_dim(), text_dim = the gensim fastText test model's dim, pose_dim 501; speakers
// ["02", "03", "05"], skeletons from sample1.bvh (03's bones x1.25 when longer_bones_for_03), a 1-frame
// template of sample1.bvh, norm stats of sample1's targets, and every gesturexl.* metadata key.
// Without with_template, the gesturexl.bvh_template key is left out (DIR/tiny_notemplate.safetensors).
std::string test_checkpoint(const std::string& dir, bool longer_bones_for_03 = false, bool with_template = true);
