// NumPy .npy reader (feature caches, targets).
#include "core/error.h"
#include "data/npy.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".npy");
  try {
    const gxl::NpyArray a = gxl::read_npy(p);
    (void)a;
  } catch (const gxl::Error&) {
  }
  return 0;
}
