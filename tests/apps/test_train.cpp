// The trainer on the bundled tiny dataset: the loss falls, and --resume is bit-identical to a straight run.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "apps/trainer.h"
#include "core/safetensors.h"
#include "data/feature_cache.h"
#include "data/npy.h"

namespace fs = std::filesystem;
using namespace gxl;
using namespace gxl::app;

namespace {
std::string tiny_config() {
  const std::string path = (fs::temp_directory_path() / "gxl_test_tiny_config.json").string();
  std::ofstream(path) << R"({"d_model": 32, "n_head": 4, "d_head": 8, "d_inner": 64, "n_self": 2, "n_cross": 1,
    "dropout": 0.1, "dropatt": 0.0, "mem_len": 90, "seg_len": 45, "speaker_dim": 4, "n_speakers": 3,
    "audio_dim": 1, "text_dim": 1, "pose_dim": 1})";
  return path;
}

TrainOptions options(const std::string& out, int64_t steps) {
  TrainOptions o;
  o.data = std::string(GXL_TESTDATA) + "/genea_tiny";
  o.vectors = std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin";
  o.config = tiny_config();
  o.out = out;
  o.steps = steps;
  o.lanes = 3;
  o.lr = 1e-3;
  o.seed = 7;
  o.quiet = true;
  return o;
}

std::vector<float> weights(const std::string& ckpt) {
  SafetensorsFile f = SafetensorsFile::open(ckpt);
  std::vector<float> all;
  for (const auto& [name, e] : f.entries()) {
    auto v = f.read_f32(name);
    all.insert(all.end(), v.begin(), v.end());
  }
  return all;
}
}  // namespace

TEST_CASE("training on the tiny dataset lowers the loss") {
  const fs::path run = fs::temp_directory_path() / "gxl_test_train_falls";
  fs::remove_all(run);
  std::vector<double> losses;
  TrainCallbacks cb;
  cb.step = [&](const StepInfo& s) { losses.push_back(s.total); };
  TrainResult r = train(options(run.string(), 60), cb);
  REQUIRE(losses.size() == 60);
  double first = 0, last = 0;
  for (int i = 0; i < 6; ++i) {
    first += losses[size_t(i)];
    last += losses[losses.size() - 1 - size_t(i)];
  }
  INFO("mean loss of the first 6 steps " << first / 6 << ", last 6 steps " << last / 6);
  CHECK(last < 0.8 * first);
  CHECK(fs::exists(r.last_ckpt));
  CHECK(fs::exists(r.best_ckpt));
  CHECK(fs::exists(run / "metrics.jsonl"));
  CHECK(fs::exists(run / "loss.png"));
}

TEST_CASE("resume after an interruption is bit-identical to a straight run") {
  const fs::path a = fs::temp_directory_path() / "gxl_test_resume_a",
                 b = fs::temp_directory_path() / "gxl_test_resume_b";
  fs::remove_all(a);
  fs::remove_all(b);
  train(options(a.string(), 12), {});
  // Interrupted at step 7, mid-epoch (an epoch is 5 steps here: 240-frame files, 45-frame segments, so
  // lane memories must be restored), then resumed to 12.
  train(options(b.string(), 7), {});
  TrainOptions resume = options(b.string(), 12);
  resume.resume = true;
  train(resume, {});
  auto wa = weights((a / "last.safetensors").string()), wb = weights((b / "last.safetensors").string());
  REQUIRE(wa.size() == wb.size());
  REQUIRE(!wa.empty());
  size_t differ = 0;
  for (size_t i = 0; i < wa.size(); ++i) differ += wa[i] != wb[i];
  CHECK(differ == 0);
  // and the interruption point really was mid-run: the step-7 weights differ from the final ones
  TrainOptions five = options((fs::temp_directory_path() / "gxl_test_resume_c").string(), 7);
  fs::remove_all(five.out);
  train(five, {});
  auto w5 = weights(five.out + "/last.safetensors");
  size_t moved = 0;
  for (size_t i = 0; i < wa.size(); ++i) moved += wa[i] != w5[i];
  CHECK(moved > 0);
}

TEST_CASE("a NaN in the training features stops training with the file named") {
  const fs::path dir = fs::temp_directory_path() / "gxl_test_train_nan";
  fs::remove_all(dir);
  PrepareOptions po;
  po.data = std::string(GXL_TESTDATA) + "/genea_tiny";
  po.out = (dir / "cache").string();
  po.vectors = std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin";
  prepare_cache(po, [](const std::string&) {});
  FeatureCache fc = load_cache(po.out);
  const CachedSession* s = nullptr;
  for (const auto& c : fc.sessions)
    if (c.split == "trn") s = &c;
  REQUIRE(s);
  NpyArray a = read_npy(s->main_audio);
  a.data[5] = std::nanf("");
  write_npy(s->main_audio, a.shape, a.data.data());
  TrainOptions o = options((dir / "run").string(), 3);
  o.data = po.out;
  o.vectors.clear();
  CHECK_THROWS_WITH(train(o, {}),
                    Catch::Contains(fs::path(s->main_audio).filename().string()) && Catch::Contains("non-finite"));
  CHECK_FALSE(fs::exists(dir / "run" / "last.safetensors"));
}
