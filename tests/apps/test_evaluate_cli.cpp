// evaluate, fgd-train and import-torch through the binary; generate --raw-out with a tensors-and-config-only
// checkpoint (as Python writes it).
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/safetensors.h"
#include "data/npy.h"
#include "test_cli_util.h"

using namespace gxl;

namespace {
const std::string kGenea = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton";
const std::string kTorch = std::string(GXL_TESTDATA) + "/torch/";
}  // namespace

TEST_CASE("evaluate: table, JSON with every key, both PNGs; import-torch output gives the same FGD") {
  TempDir tmp("evaluate_cli");
  const std::string gen = tmp.path + "/gen";
  std::filesystem::create_directories(gen);
  std::filesystem::copy(kGenea + "/sample1.bvh", gen + "/sample1.bvh");
  const CliResult r = run_cli({"evaluate", "--natural", kGenea, "--generated", gen, "--fgd-checkpoint",
                               kTorch + "embedding_net.pt", "--json", tmp.path + "/m.json", "--plots", tmp.path});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK_THAT(r.output, Catch::Contains("Hellinger speed") && Catch::Contains("FGD on raw windows"));
  std::ifstream f(tmp.path + "/m.json");
  const auto j = nlohmann::json::parse(f);
  CHECK(j.size() == 14);
  CHECK(j["files_natural"] == 2);
  CHECK(j["files_generated"] == 1);
  CHECK(j["fgd"].get<double>() > 0);
  for (const char* png : {"/speed_histogram.png", "/acceleration_histogram.png"})
    CHECK(std::filesystem::file_size(tmp.path + png) > 1000);
  const CliResult imp =
      run_cli({"import-torch", kTorch + "embedding_net.pt", tmp.path + "/x.safetensors", "--prefix", "gen_dict."});
  INFO(imp.output);
  REQUIRE(imp.status == 0);
  const SafetensorsFile sf = SafetensorsFile::open(tmp.path + "/x.safetensors");
  CHECK(sf.contains("pose_encoder.net.0.0.weight"));
  CHECK(sf.metadata().at("gesturexl.torch_dtypes").find("num_batches_tracked") != std::string::npos);
  const CliResult r2 = run_cli({"evaluate", "--natural", kGenea, "--generated", gen, "--fgd-checkpoint",
                                tmp.path + "/x.safetensors", "--json", tmp.path + "/m2.json", "--no-fgd-raw"});
  REQUIRE(r2.status == 0);
  std::ifstream f2(tmp.path + "/m2.json");
  const auto j2 = nlohmann::json::parse(f2);
  CHECK(j2["fgd"].get<double>() == Approx(j["fgd"].get<double>()).epsilon(1e-9));
  CHECK(j2["fgd_raw"].is_null());
  const CliResult bad = run_cli({"evaluate", "--natural", kTorch, "--generated", gen});
  CHECK(bad.status != 0);
  CHECK_THAT(bad.output, Catch::Contains("no .bvh file"));
}

TEST_CASE("fgd-train: the loss falls and evaluate takes its output") {
  TempDir tmp("fgd_train_cli");
  const CliResult r =
      run_cli({"fgd-train", "--data", kGenea, "--out", tmp.path + "/e.safetensors", "--epochs", "6", "--batch", "32"});
  INFO(r.output);
  REQUIRE(r.status == 0);
  double first = 0, last = 0;
  REQUIRE(std::sscanf(r.output.substr(r.output.find("loss per batch")).c_str(), "loss per batch %lf (epoch 1) -> %lf",
                      &first, &last) == 2);
  CHECK(last < first);
  const SafetensorsFile sf = SafetensorsFile::open(tmp.path + "/e.safetensors");
  CHECK(sf.contains("norm.mean"));
  CHECK(sf.contains("decoder.net.7.weight"));
  const CliResult ev = run_cli({"evaluate", "--natural", kGenea, "--generated", kGenea + "/sample2.bvh",
                                "--fgd-checkpoint", tmp.path + "/e.safetensors", "--no-fgd-raw"});
  INFO(ev.output);
  CHECK(ev.status == 0);
}

TEST_CASE("generate --raw-out runs a checkpoint with only tensors and gesturexl.config") {
  // tiny_model.safetensors is written by numpy (scripts/make_safetensors_fixture.py): no norm_stats, no speakers
  TempDir tmp("raw_out_minimal");
  std::vector<float> a(12 * 3, 0.25f), t(12 * 2, -0.5f);
  write_npy(tmp.path + "/a.npy", {12, 3}, a.data());
  write_npy(tmp.path + "/t.npy", {12, 2}, t.data());
  const std::string ck = std::string(GXL_TESTDATA) + "/safetensors/tiny_model.safetensors";
  const CliResult r = run_cli({"generate", "--checkpoint", ck, "--main-audio", tmp.path + "/a.npy", "--main-text",
                               tmp.path + "/t.npy", "--inter-audio", tmp.path + "/a.npy", "--inter-text",
                               tmp.path + "/t.npy", "--main-speaker", "1", "--raw-out", tmp.path + "/y.npy"});
  INFO(r.output);
  REQUIRE(r.status == 0);
  const NpyArray y = read_npy(tmp.path + "/y.npy");
  CHECK(y.shape == std::vector<int64_t>{12, 9});
  // BVH output still needs what it uses, with a clear error
  const CliResult b =
      run_cli({"generate", "--checkpoint", ck, "--main-wav",
               std::string(GXL_TESTDATA) + "/speech/mfa/acoustic_corpus.wav", "--main-transcript",
               std::string(GXL_TESTDATA) + "/speech/mfa/acoustic_corpus.TextGrid", "--out", tmp.path + "/o.bvh"});
  CHECK(b.status != 0);
  CHECK_THAT(b.output, Catch::Contains("gesturexl."));
}
