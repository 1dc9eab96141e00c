// The NaN stop of the trainer: a non-finite gradient is traced by re-running the step with the checked
// backward (the op and the parameter are named), a non-finite loss by the first non-finite value.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "apps/batch.h"
#include "apps/lane_plan.h"
#include "apps/train_step.h"
#include "apps/trainer.h"
#include "apps/training_data.h"
#include "core/safetensors.h"

namespace fs = std::filesystem;
using namespace gxl;
using namespace gxl::app;

namespace {

const char* kTinyConfig = R"({"d_model": 32, "n_head": 4, "d_head": 8, "d_inner": 64, "n_self": 2, "n_cross": 1,
    "dropout": 0.1, "dropatt": 0.0, "mem_len": 90, "seg_len": 45, "speaker_dim": 4, "n_speakers": 3,
    "audio_dim": 1, "text_dim": 1, "pose_dim": 1})";

TrainOptions options(const fs::path& dir, int64_t steps) {
  fs::create_directories(dir);
  TrainOptions o;
  o.config = (dir / "config.json").string();
  std::ofstream(o.config) << kTinyConfig;
  o.data = std::string(GXL_TESTDATA) + "/genea_tiny";
  o.vectors = std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin";
  o.out = (dir / "run").string();
  o.steps = steps;
  o.lanes = 3;
  o.lr = 1e-3;
  o.seed = 7;
  o.quiet = true;
  return o;
}

// Huge speaker embeddings behind zero weights: the forward sees 0 * 3e38 = 0 and stays finite, but the
// feature_embedding weight's gradient is dy * 3e38 summed over the frames, which overflows.
void poison_speaker_embedding(const std::string& name, std::vector<float>& v, int64_t cols, int64_t speaker_dim) {
  if (name == "speaker_embedding.weight")
    for (auto& x : v) x = 3e38f;
  if (name == "feature_embedding.weight")
    for (size_t i = 0; i < v.size(); ++i)
      if (int64_t(i) % cols < speaker_dim) v[i] = 0;
}

// Rewrites a checkpoint's weights through `edit(name, values)`, keeping the metadata.
template <class F>
void edit_checkpoint(const std::string& in, const std::string& out, F edit) {
  SafetensorsFile f = SafetensorsFile::open(in);
  std::map<std::string, std::vector<float>> values;
  std::vector<SafetensorsTensorRef> refs;
  for (const auto& [name, e] : f.entries()) {
    if (name.rfind("optimizer.", 0) == 0) continue;
    values[name] = f.read_f32(name);
    edit(name, values[name], e.shape);
  }
  for (const auto& [name, v] : values) refs.push_back({name, f.entry(name).shape, v.data()});
  write_safetensors(out, refs, f.metadata());
}

}  // namespace

TEST_CASE("a non-finite gradient stops training naming the op whose backward made it and the parameter") {
  const fs::path dir = fs::temp_directory_path() / "gxl_test_train_nonfinite_grad";
  fs::remove_all(dir);
  train(options(dir / "seed", 1), {});  // a checkpoint of the right layout to poison
  const std::string poisoned = (dir / "poisoned.safetensors").string();
  edit_checkpoint((dir / "seed" / "run" / "last.safetensors").string(), poisoned,
                  [](const std::string& name, std::vector<float>& v, const std::vector<int64_t>& shape) {
                    if (name == "feature_embedding.weight" || name == "speaker_embedding.weight")
                      poison_speaker_embedding(name, v, shape[1], 4);
                  });
  TrainOptions o = options(dir / "poisoned", 3);
  o.init = poisoned;
  CHECK_THROWS_WITH(train(o, {}), Catch::Contains("non-finite gradient norm at step 1 (epoch 0)") &&
                                      Catch::Contains("made by the backward of op #") && Catch::Contains("'linear'") &&
                                      Catch::Contains("'feature_embedding.weight'") &&
                                      Catch::Contains("last good checkpoint: none"));
}

TEST_CASE("a non-finite loss names the first non-finite value; a NaN weight is refused at load") {
  const fs::path dir = fs::temp_directory_path() / "gxl_test_train_nonfinite_loss";
  fs::remove_all(dir);
  train(options(dir / "seed", 1), {});
  const std::string seed = (dir / "seed" / "run" / "last.safetensors").string();
  // A finite but huge bias: the forward overflows (layer_norm's variance of 3e38 is inf), the weights load.
  const std::string huge = (dir / "huge.safetensors").string();
  edit_checkpoint(seed, huge, [](const std::string& name, std::vector<float>& v, const std::vector<int64_t>&) {
    if (name == "feature_embedding.bias") v[3] = 3e38f;
  });
  TrainOptions o = options(dir / "huge", 3);
  o.init = huge;
  CHECK_THROWS_WITH(train(o, {}), Catch::Contains("non-finite loss at step 1 (epoch 0)") &&
                                      Catch::Contains("first non-finite: value of op #"));
  // A NaN weight never reaches a step: loading names the tensor.
  const std::string nan = (dir / "nan.safetensors").string();
  edit_checkpoint(seed, nan, [](const std::string& name, std::vector<float>& v, const std::vector<int64_t>&) {
    if (name == "feature_embedding.bias") v[3] = std::nanf("");
  });
  TrainOptions on = options(dir / "nan", 3);
  on.init = nan;
  CHECK_THROWS_WITH(train(on, {}), Catch::Contains("'feature_embedding.bias' holds a non-finite value"));
}

TEST_CASE("the checked re-run repeats the failed step from the lane memories and dropout position before it") {
  const fs::path dir = fs::temp_directory_path() / "gxl_test_train_nonfinite_rerun";
  fs::remove_all(dir);
  const TrainOptions o = options(dir, 1);
  const TrainingData data = load_training_data(o.data, o.vectors, o.out, [](const std::string&) {});
  ModelConfig cfg = ModelConfig::load(o.config);
  cfg.audio_dim = data.audio_dim;
  cfg.text_dim = data.text_dim;
  cfg.pose_dim = data.pose_dim;
  cfg.n_speakers = int64_t(data.speakers.size());
  GestureXL<float> model(cfg);
  model.init(3);
  AdamW<float> adam(model.params(), {});
  const StepModel sm{model, adam, data.pose_stats, o.loss, 0};
  Memory<float> mem = model.make_memory(3);
  Rng dropout(5);
  Tape<float> tape;
  StepRewind before;
  const LanePlan plan = plan_epoch(data.trn, 3, cfg.seg_len, 1, 0);
  REQUIRE(plan.steps >= 3);
  Batch b;
  for (int64_t s = 0; s < 2; ++s) {  // two good steps: the memories hold the past
    assemble_batch(plan, data, s, cfg.seg_len, b);
    REQUIRE(train_step(tape, sm, b, mem, dropout, before).nonfinite.empty());
  }
  REQUIRE(mem.held() > 0);
  ParamStore<float>& ps = model.params();
  for (int i = 0; i < ps.size(); ++i) {
    std::vector<float> v(ps.value(i), ps.value(i) + ps.entry(i).shape.numel());
    poison_speaker_embedding(ps.entry(i).name, v, ps.entry(i).shape.nd > 1 ? ps.entry(i).shape[1] : 1, cfg.speaker_dim);
    std::copy(v.begin(), v.end(), ps.value(i));
  }
  const std::vector<float> weights(ps.values(), ps.values() + ps.numel());
  // the reference: the unchecked step from the same state, on copies
  assemble_batch(plan, data, 2, cfg.seg_len, b);
  Memory<float> mem_ref = mem;
  Rng dropout_ref = dropout;
  {
    Tape<float> t;
    compute_gradients(t, sm, b, mem_ref, dropout_ref);
    ps.zero_grad();
  }
  const StepResult r = train_step(tape, sm, b, mem, dropout, before);
  CHECK(std::isfinite(r.loss.total));
  CHECK_FALSE(std::isfinite(r.grad_norm));
  CHECK_THAT(r.nonfinite,
             Catch::Contains("re-run with checked backward") && Catch::Contains("'feature_embedding.weight'"));
  // ran once more from the saved state, not from the state the failed step left: same memories, same stream
  CHECK(dropout.counter == dropout_ref.counter);
  CHECK(mem.count == mem_ref.count);
  for (size_t s = 0; s < mem.slots.size(); ++s) CHECK(mem.slots[s] == mem_ref.slots[s]);
  // and nothing was applied
  CHECK(std::equal(weights.begin(), weights.end(), ps.values()));
}
