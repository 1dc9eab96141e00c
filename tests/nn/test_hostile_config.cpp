// Hostile model configs: sizes that would allocate gigabytes fail before any model is built, naming the file.
#include <catch2/catch.hpp>

#include <filesystem>
#include <functional>

#include "core/error.h"
#include "core/safetensors.h"
#include "nn/checkpoint.h"
#include "nn/config.h"
#include "tests/test_util.h"

using namespace gxl;
using gxl::test::error_of;
using gxl::test::slurp;
namespace fs = std::filesystem;

TEST_CASE("hostile: a 64k-wide config is refused before allocation", "[hostile][config]") {
  const std::string p = std::string(GXL_TESTDATA) + "/hostile/config_65536.json";
  CHECK(error_of([&] { ModelConfig::load(p); }) ==
        p + ": config: about 5.36562e+10 parameters (d_model 65536, d_inner 65536, n_head x d_head 1024, 6 layers), "
            "more than the limit 268435456");
  nlohmann::json j = ModelConfig().to_json();
  j["seg_len"] = int64_t(1) << 40;
  CHECK(error_of([&] { ModelConfig::from_json(j, "cfg"); }) ==
        "cfg: config: seg_len is 1099511627776, more than the limit 1048576");
  CHECK(ModelConfig().approx_params() < double(int64_t(1) << 28));  // the paper configuration fits
}

TEST_CASE("hostile: a checkpoint whose stored config disagrees with its tensors fails before the model is built",
          "[hostile][config]") {
  const fs::path d = fs::temp_directory_path() / "gxl_hostile_ckpt";
  fs::create_directories(d);
  const std::string p = (d / "small.safetensors").string();
  ModelConfig c;
  c.d_model = 8192;  // large but under the limits, next to tiny tensors
  c.d_inner = 8192;
  c.n_head = 1;
  c.d_head = 8;
  c.n_self = 1;
  c.n_cross = 0;
  std::vector<float> w(16, 0.f);
  write_safetensors(p, {{"r_w_bias", {1, 8}, w.data()}}, {{kCheckpointConfigKey, c.to_json().dump()}});
  CHECK(error_of([&] { read_checkpoint_info(p); }) ==
        p + ": missing model tensor 'speaker_embedding.weight' (expected shape [17, 8])");
  fs::remove_all(d);
}
