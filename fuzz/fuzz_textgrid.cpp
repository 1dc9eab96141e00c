// Praat TextGrid (long and short text formats), then the frame alignment.
#include "core/error.h"
#include "data/transcript.h"
#include "fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string p = gxl::fuzz::input_file(data, size, ".TextGrid");
  try {
    const auto w = gxl::read_textgrid(p);
    (void)gxl::align_words(w, 300, 30);
  } catch (const gxl::Error&) {
  }
  return 0;
}
