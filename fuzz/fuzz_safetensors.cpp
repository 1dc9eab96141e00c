// safetensors reader: header validation, then every tensor read as float where the dtype allows.
#include "core/error.h"
#include "core/safetensors.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".safetensors");
  try {
    const gxl::SafetensorsFile f = gxl::SafetensorsFile::open(p);
    for (const auto& [name, e] : f.entries()) {
      if (e.dtype == "F32" || e.dtype == "F64" || e.dtype == "F16" || e.dtype == "BF16") (void)f.read_f32(name);
    }
  } catch (const gxl::Error&) {
  }
  return 0;
}
