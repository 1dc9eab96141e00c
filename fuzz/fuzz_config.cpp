// Model config JSON (the --config file and a checkpoint's stored config take the same path).
#include "core/error.h"
#include "fuzz/fuzz_input.h"
#include "nn/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".json");
  try {
    const gxl::ModelConfig c = gxl::ModelConfig::load(p);
    (void)gxl::ModelConfig::from_json(c.to_json());
  } catch (const gxl::Error&) {
  }
  return 0;
}
