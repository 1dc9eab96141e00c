// The PyTorch checkpoint reader against fixtures written by torch itself (scripts/make_torch_fixture.py):
// every tensor and scalar equals what torch saw, views and dtypes included; bad files are clear errors.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/torch_checkpoint.h"

using namespace gxl;

namespace {
const std::string kDir = std::string(GXL_TESTDATA) + "/torch/";
std::string error_of(const std::string& path) {
  try {
    TorchCheckpoint::open(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("torch checkpoint: every tensor and scalar of tiny.pt equals torch's view of it") {
  const TorchCheckpoint ck = TorchCheckpoint::open(kDir + "tiny.pt");
  std::ifstream f(kDir + "tiny.json");
  const nlohmann::json ref = nlohmann::json::parse(f);
  REQUIRE(ck.names().size() == ref["tensors"].size());
  for (auto& [name, t] : ref["tensors"].items()) {
    INFO(name);
    REQUIRE(ck.contains(name));
    CHECK(ck.tensor(name).shape == t["shape"].get<std::vector<int64_t>>());
    const std::vector<double> v = ck.read_f64(name), want = t["values"].get<std::vector<double>>();
    REQUIRE(v.size() == want.size());
    for (size_t i = 0; i < v.size(); ++i) CHECK(v[i] == want[i]);
  }
  CHECK(ck.tensor("sd.1.num_batches_tracked").dtype == "I64");
  CHECK(ck.tensor("view_t").stride == std::vector<int64_t>{1, 4});
  CHECK(ck.tensor("slice").offset == 5);
  CHECK(ck.tensor("f16").dtype == "F16");
  CHECK(ck.tensor("bf16").dtype == "BF16");
  for (auto& [name, v] : ref["scalars"].items()) CHECK(ck.scalar(name) == v.get<double>());
  CHECK(ck.scalars().count("name") == 0);  // strings are skipped
  CHECK(ck.read_f32("f64")[0] == 1.5f);
}

TEST_CASE("torch checkpoint: the FGD autoencoder fixture has the challenge's keys") {
  const TorchCheckpoint ck = TorchCheckpoint::open(kDir + "embedding_net.pt");
  CHECK(ck.scalar("pose_dim") == 168);
  CHECK(ck.scalar("n_frames") == 30);
  CHECK(ck.tensor("gen_dict.pose_encoder.net.0.0.weight").shape == std::vector<int64_t>{128, 168, 3});
  CHECK(ck.tensor("gen_dict.decoder.net.7.weight").shape == std::vector<int64_t>{168, 32, 3});
}

TEST_CASE("torch checkpoint: bad files are errors naming the file and the key") {
  std::string e = error_of(kDir + "not_zip.pt");
  CHECK_THAT(e, Catch::Contains("not_zip.pt") && Catch::Contains("not a PyTorch zip checkpoint"));
  e = error_of(kDir + "bad_opcode.pt");
  CHECK_THAT(e, Catch::Contains("bad_opcode.pt") && Catch::Contains("unsupported pickle opcode 0x8f") &&
                    Catch::Contains("weights"));
  e = error_of(kDir + "bad_storage.pt");
  CHECK_THAT(e, Catch::Contains("bad_storage.pt") && Catch::Contains("tensor w") && Catch::Contains("holds 2"));
  e = error_of(kDir + "missing.pt");
  CHECK_THAT(e, Catch::Contains("missing.pt"));
  const TorchCheckpoint ck = TorchCheckpoint::open(kDir + "tiny.pt");
  try {
    ck.tensor("nope");
    FAIL("no error");
  } catch (const Error& err) {
    CHECK_THAT(std::string(err.what()), Catch::Contains("tiny.pt") && Catch::Contains("'nope'"));
  }
}
