// GENEA metadata.csv rows.
#include "core/error.h"
#include "data/genea_dataset.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".csv");
  try {
    (void)gxl::read_metadata(p);
  } catch (const gxl::Error&) {
  }
  return 0;
}
