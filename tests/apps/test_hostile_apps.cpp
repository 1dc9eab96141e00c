// Hostile inputs at the command level: the resume sidecar, outputs that alias inputs, absurd limits,
// non-finite weights and a checkpoint without training state.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "apps/memory_sidecar.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "data/bvh.h"
#include "test_cli_util.h"
#include "tests/test_util.h"

using namespace gxl;
using gxl::test::error_of;
using gxl::test::slurp;
namespace fs = std::filesystem;

namespace {
const std::string kWav = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_2_2.wav";
const std::string kGrid = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_2_2.TextGrid";
const std::string kFlac = std::string(GXL_TESTDATA) + "/speech/mfa/mfa_michael.flac";

}  // namespace

TEST_CASE("hostile: train --resume validates memory.count of the lane-memory sidecar", "[hostile][train]") {
  Memory<float> mem(2, 1, 4, 2);
  const std::string f = "memory-step7.safetensors";
  CHECK(error_of([&] {
          app::restore_lane_counts(mem, {1e6f, 0}, f);
        }) == f + ": memory.count of lane 0 is 1e+06, expected a whole number in 0..4");
  CHECK(error_of([&] {
          app::restore_lane_counts(mem, {0, -100}, f);
        }) == f + ": memory.count of lane 1 is -100, expected a whole number in 0..4");
  CHECK(error_of([&] {
          app::restore_lane_counts(mem, {INFINITY, 0}, f);
        }) == f + ": memory.count of lane 0 is inf, expected a whole number in 0..4");
  CHECK(error_of([&] {
          app::restore_lane_counts(mem, {NAN, 0}, f);
        }) == f + ": memory.count of lane 0 is nan, expected a whole number in 0..4");
  CHECK(error_of([&] {
          app::restore_lane_counts(mem, {1.5f, 0}, f);
        }) == f + ": memory.count of lane 0 is 1.5, expected a whole number in 0..4");
  CHECK(error_of([&] { app::restore_lane_counts(mem, {1}, f); }) == f + ": memory.count has 1 lanes, expected 2");
  CHECK(mem.count == std::vector<int64_t>{0, 0});  // nothing changed by a refused file
  app::restore_lane_counts(mem, {4, 2}, f);
  CHECK(mem.count == std::vector<int64_t>{4, 2});
}

TEST_CASE("hostile: features and bvh never replace their input", "[hostile][cli]") {
  TempDir tmp("hostile_alias");
  const std::string m = tmp.path + "/m.flac";
  fs::copy_file(kFlac, m);
  const std::string before = slurp(m);
  // The same file under another spelling: ./, ../, a hard link.
  const std::string up = tmp.path + "/../" + fs::path(tmp.path).filename().string() + "/m.flac";
  fs::create_hard_link(m, tmp.path + "/hard.flac");
  for (const std::string& out : {tmp.path + "/./m.flac", up, tmp.path + "/hard.flac"}) {
    const CliResult r = run_cli({"features", "audio", m, "--out", out});
    INFO(r.output);
    CHECK(r.status != 0);
    CHECK(r.output.find(out + ": refusing to overwrite the input file " + m) != std::string::npos);
  }
  CHECK(slurp(m) == before);

  // bvh resample b.bvh.tmp --out b.bvh: the writer's temporary used to be the input's name.
  const std::string in = tmp.path + "/b.bvh.tmp", out = tmp.path + "/b.bvh";
  fs::copy_file(std::string(GXL_TESTDATA) + "/hostile/bvh_frames_999999999.bvh", in);
  const std::string bvh_before = slurp(in);
  const CliResult r = run_cli({"bvh", "resample", in, "--fps", "15", "--out", out});
  INFO(r.output);
  CHECK(r.status == 0);
  CHECK(slurp(in) == bvh_before);
  CHECK(read_bvh(out).num_frames == 1);
}

TEST_CASE("hostile: generate with absurd limits and non-finite weights", "[hostile][generate]") {
  TempDir tmp("hostile_gen");
  const std::string ck = test_checkpoint(tmp.path);
  {  // --seconds 1e300 means "no limit", not an int64 overflow
    const std::string out = tmp.path + "/all.bvh";
    const CliResult r = run_cli({"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid,
                                 "--seconds", "1e300", "--out", out});
    INFO(r.output);
    REQUIRE(r.status == 0);
    CHECK(read_bvh(out).num_frames == 1860);
    const CliResult inf =
        run_cli({"generate", "--checkpoint", ck, "--main-wav", kWav, "--seconds", "inf", "--out", out});
    CHECK(inf.status != 0);
    CHECK(inf.output.find("generate: --seconds must be a finite number > 0, got inf") != std::string::npos);
  }
  {  // one NaN weight: an error naming the file and tensor, and no BVH
    const SafetensorsFile f = SafetensorsFile::open(ck);
    std::vector<std::vector<float>> data;
    std::vector<SafetensorsTensorRef> refs;
    for (const auto& [name, e] : f.entries()) data.push_back(f.read_f32(name));
    size_t i = 0;
    for (const auto& [name, e] : f.entries()) {
      if (name == "decoder.weight") data[i][0] = NAN;
      refs.push_back({name, e.shape, data[i].data()});
      ++i;
    }
    const std::string bad = tmp.path + "/nan.safetensors";
    write_safetensors(bad, refs, f.metadata());
    const std::string out = tmp.path + "/nan.bvh";
    const CliResult r =
        run_cli({"generate", "--checkpoint", bad, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out});
    INFO(r.output);
    CHECK(r.status != 0);
    CHECK(r.output.find(bad + ": tensor 'decoder.weight' holds a non-finite value (nan) at index 0") !=
          std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("hostile: train --resume of a model-only checkpoint says so", "[hostile][train]") {
  TempDir tmp("hostile_resume");
  const std::string run = tmp.path + "/run";
  fs::create_directories(run);
  {  // the test checkpoint without its training state, as a model export would be
    const SafetensorsFile f = SafetensorsFile::open(test_checkpoint(tmp.path));
    std::vector<std::vector<float>> data;
    std::vector<SafetensorsTensorRef> refs;
    for (const auto& [name, e] : f.entries()) data.push_back(f.read_f32(name));
    size_t i = 0;
    for (const auto& [name, e] : f.entries()) refs.push_back({name, e.shape, data[i++].data()});
    std::map<std::string, std::string> meta = f.metadata();
    REQUIRE(meta.erase("gesturexl.train_state") == 1);
    write_safetensors(run + "/last.safetensors", refs, meta);
  }
  const CliResult r = run_cli({"train", "--data", tmp.path, "--resume", "--out", run, "--epochs", "1"});
  INFO(r.output);
  CHECK(r.status != 0);
  CHECK(r.output.find("train --resume: '" + run +
                      "/last.safetensors' has no training state (metadata "
                      "'gesturexl.train_state'): it holds a model only; start a new run with --init " +
                      run + "/last.safetensors") != std::string::npos);
}
